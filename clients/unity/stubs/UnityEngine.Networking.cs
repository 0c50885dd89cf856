// Compile-only stand-ins for UnityEngine.Networking (UnityWebRequest and its handlers), as used by
// clients/unity/PackseqClient.cs; see UnityEngine.cs.
using System;

namespace UnityEngine.Networking
{
    public class UploadHandler : IDisposable
    {
        public void Dispose() { }
    }

    public sealed class UploadHandlerRaw : UploadHandler
    {
        public UploadHandlerRaw(byte[] data) { }
    }

    public class DownloadHandler : IDisposable
    {
        public string text { get { throw new NotImplementedException(); } }
        public void Dispose() { }
    }

    public sealed class DownloadHandlerBuffer : DownloadHandler { }

    public sealed class UnityWebRequestAsyncOperation : AsyncOperation
    {
        public UnityWebRequest webRequest { get { throw new NotImplementedException(); } }
    }

    public class UnityWebRequest : IDisposable
    {
        public enum Result { InProgress, Success, ConnectionError, ProtocolError, DataProcessingError }

        public UnityWebRequest(string url, string method) { }
        public UploadHandler uploadHandler { get; set; }
        public DownloadHandler downloadHandler { get; set; }
        public int timeout { get; set; }
        public Result result { get { throw new NotImplementedException(); } }
        public long responseCode { get { throw new NotImplementedException(); } }
        public string error { get { throw new NotImplementedException(); } }
        public void SetRequestHeader(string name, string value) { }
        public UnityWebRequestAsyncOperation SendWebRequest() { throw new NotImplementedException(); }
        public void Dispose() { }
    }
}
