// UnityWebRequest over System.Net.HttpWebRequest, synchronous (the request is done when SendWebRequest
// returns), with Unity's result codes: Success for 2xx, ProtocolError with the status and body for an HTTP
// error, ConnectionError with responseCode 0 when nothing answered.
using System;
using System.IO;
using System.Net;
using System.Text;

namespace UnityEngine.Networking
{
    public class UploadHandler : IDisposable
    {
        internal byte[] data;
        public void Dispose() { }
    }

    public sealed class UploadHandlerRaw : UploadHandler
    {
        public UploadHandlerRaw(byte[] data) { this.data = data; }
    }

    public class DownloadHandler : IDisposable
    {
        internal string body = "";
        public string text { get { return body; } }
        public void Dispose() { }
    }

    public sealed class DownloadHandlerBuffer : DownloadHandler { }

    public sealed class UnityWebRequestAsyncOperation : AsyncOperation
    {
        internal UnityWebRequest request;
        public UnityWebRequest webRequest { get { return request; } }
    }

    public class UnityWebRequest : IDisposable
    {
        public enum Result { InProgress, Success, ConnectionError, ProtocolError, DataProcessingError }

        readonly string url, method;
        readonly WebHeaderCollection headers = new WebHeaderCollection();
        string contentType;

        public UnityWebRequest(string url, string method) { this.url = url; this.method = method; }
        public UploadHandler uploadHandler { get; set; }
        public DownloadHandler downloadHandler { get; set; }
        public int timeout { get; set; }
        public Result result { get; private set; }
        public long responseCode { get; private set; }
        public string error { get; private set; }

        public void SetRequestHeader(string name, string value)
        {
            if (name == "Content-Type") contentType = value;
            else headers[name] = value;
        }

        public UnityWebRequestAsyncOperation SendWebRequest()
        {
            var request = (HttpWebRequest)WebRequest.Create(url);
            request.Method = method;
            request.Headers = headers;
            request.KeepAlive = false;
            if (timeout > 0) request.Timeout = timeout * 1000;
            try
            {
                if (uploadHandler != null)
                {
                    request.ContentType = contentType;
                    request.ContentLength = uploadHandler.data.Length;
                    using (Stream s = request.GetRequestStream()) s.Write(uploadHandler.data, 0, uploadHandler.data.Length);
                }
                using (var response = (HttpWebResponse)request.GetResponse()) Read(response);
                result = Result.Success;
            }
            catch (WebException e)
            {
                var response = e.Response as HttpWebResponse;
                if (response == null)
                {
                    result = Result.ConnectionError;
                    responseCode = 0;
                    error = "Cannot connect to destination host (" + e.Status + ")";
                }
                else
                {
                    using (response)
                    {
                        error = "HTTP/1.1 " + (int)response.StatusCode + " " + response.StatusDescription;
                        Read(response);
                    }
                    result = Result.ProtocolError;
                }
            }
            return new UnityWebRequestAsyncOperation { request = this };
        }

        void Read(HttpWebResponse response)
        {
            responseCode = (long)response.StatusCode;
            using (var reader = new StreamReader(response.GetResponseStream(), Encoding.UTF8))
            {
                string body = reader.ReadToEnd();
                if (downloadHandler != null) downloadHandler.body = body;
            }
        }

        public void Dispose() { }
    }
}
