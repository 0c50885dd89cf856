// packseq serve from Unity: one JSON request at a time (UnityWebRequest), the bodies written by hand, the
// answers read with JsonUtility, and every refusal turned into a PackseqError.
// Part of packseq (clients/unity/); docs/unity.md explains the set-up. Unity 2020.3 or later, no package needed.
using System;
using System.Collections;
using System.Globalization;
using System.Text;
using UnityEngine;
using UnityEngine.Networking;

namespace Packseq
{
    // ---- answers (JsonUtility maps public fields by name; fields the server adds are ignored) --------------

    [Serializable]
    public class SessionOptions
    {
        public long seed;                        // fixed by the server at creation: a re-created session replays identically
    }

    // Where the service suggests putting next[0] (box frame: metres, origin at the centre of the box floor, y up).
    // JsonUtility cannot read null into a class, so a missing suggestion arrives with an empty "object": see IsSet.
    [Serializable]
    public class Suggestion
    {
        public string @object;                   // "@object" is read and written as "object"
        public float[] position;                 // [x, y, z] of the mesh origin, m
        public float[] quaternion;               // [x, y, z, w]
        public string face;
        public float height;                     // fill height after it, m
        public bool feasible;

        public bool IsSet { get { return !string.IsNullOrEmpty(@object) && position != null && position.Length == 3; } }
    }

    [Serializable]
    public class SessionReply                    // POST /v1/sessions, GET /v1/sessions/{id}
    {
        public string id;
        public string[] next;
        public string[] remaining;
        public bool done;
        public SessionOptions options;
        public Suggestion suggestion;
    }

    [Serializable]
    public class PlacedReply                     // POST /v1/sessions/{id}/placed
    {
        public string[] next;
        public string[] remaining;
        public bool done;
        public bool replanned;
        public Suggestion suggestion;
    }

    [Serializable]
    public class ErrorDetail { public string code; public string message; public string[] suggestions; }

    [Serializable]
    public class ErrorBody { public ErrorDetail error; }

    // A refusal ({"error": {"code", "message", ...}}), or a failure with no such body: status 0 = no answer at all.
    public class PackseqError
    {
        public readonly long status;
        public readonly string code;
        public readonly string message;
        public readonly string[] suggestions;

        public PackseqError(long status, string code, string message, string[] suggestions = null)
        {
            this.status = status;
            this.code = code;
            this.message = message;
            this.suggestions = suggestions ?? new string[0];
        }

        public bool IsSessionGone { get { return status == 404 && code == "session_not_found"; } }
        public bool IsConnectionError { get { return status == 0; } }

        // The service's error body if the text is one; anything else (an HTML page from a proxy, an empty body,
        // truncated JSON) becomes a plain error instead of an exception from JsonUtility.
        public static PackseqError From(long status, string text, string transportError)
        {
            ErrorBody body = null;
            if (!string.IsNullOrEmpty(text) && text.TrimStart().StartsWith("{", StringComparison.Ordinal))
            {
                try { body = JsonUtility.FromJson<ErrorBody>(text); }
                catch (Exception) { body = null; }
            }
            if (body != null && body.error != null && !string.IsNullOrEmpty(body.error.code))
                return new PackseqError(status, body.error.code, body.error.message, body.error.suggestions);
            string excerpt = string.IsNullOrEmpty(text) ? "" : ": " + (text.Length > 200 ? text.Substring(0, 200) : text);
            string code = status == 0 ? "connection_error" : "http_" + status;
            return new PackseqError(status, code, (transportError ?? "no answer") + excerpt);
        }

        public override string ToString()
        {
            string hint = suggestions.Length > 0 ? " (did you mean " + string.Join(", ", suggestions) + "?)" : "";
            return "packseq " + status + " " + code + ": " + message + hint;
        }
    }

    // ---- request bodies, written by hand: JsonUtility cannot write null (an unmeasured height, the model's
    // default method) and would write every field; numbers are written with the invariant culture ("0.5", never
    // "0,5" on a German or French system). --------------------------------------------------------------------

    public static class PackseqJson
    {
        public static string Quote(string s)
        {
            if (s == null) return "null";
            var sb = new StringBuilder(s.Length + 2);
            sb.Append('"');
            foreach (char c in s)
            {
                switch (c)
                {
                    case '"': sb.Append("\\\""); break;
                    case '\\': sb.Append("\\\\"); break;
                    case '\n': sb.Append("\\n"); break;
                    case '\r': sb.Append("\\r"); break;
                    case '\t': sb.Append("\\t"); break;
                    default:
                        if (c < ' ') sb.Append("\\u").Append(((int)c).ToString("x4", CultureInfo.InvariantCulture));
                        else sb.Append(c);
                        break;
                }
            }
            return sb.Append('"').ToString();
        }

        // A number, or null when there is none (NaN and infinities are not JSON either).
        public static string Number(float? value)
        {
            if (!value.HasValue || float.IsNaN(value.Value) || float.IsInfinity(value.Value)) return "null";
            return value.Value.ToString("R", CultureInfo.InvariantCulture);
        }

        // POST /v1/sessions. method: null or "" = the served model's default; maxLength 0 = no limit (Beam-N);
        // seed: only when re-creating a session, so that it plans as the first one did.
        public static string SessionCreate(string[] objects, string method, int maxLength, float stackHeight, long? seed)
        {
            var sb = new StringBuilder("{\"objects\":[");
            for (int i = 0; i < objects.Length; i++)
            {
                if (i > 0) sb.Append(',');
                sb.Append(Quote(objects[i]));
            }
            sb.Append("],\"method\":").Append(string.IsNullOrEmpty(method) ? "null" : Quote(method));
            sb.Append(",\"max_length\":").Append(maxLength.ToString(CultureInfo.InvariantCulture));
            sb.Append(",\"stack_height\":").Append(Number(stackHeight));
            if (seed.HasValue) sb.Append(",\"seed\":").Append(seed.Value.ToString(CultureInfo.InvariantCulture));
            return sb.Append('}').ToString();
        }

        // POST /v1/sessions/{id}/placed. height null = not measured (no stack detection for this placement);
        // position (m) and rotation in the box frame only when given (a server without placement poses refuses them).
        public static string Placed(string key, float? height, Vector3? position, Quaternion? rotation)
        {
            var sb = new StringBuilder("{\"object\":").Append(Quote(key));
            sb.Append(",\"height\":").Append(Number(height));
            if (position.HasValue)
            {
                Vector3 p = position.Value;
                sb.Append(",\"position\":[").Append(Number(p.x)).Append(',').Append(Number(p.y)).Append(',')
                  .Append(Number(p.z)).Append(']');
            }
            if (rotation.HasValue)
            {
                Quaternion q = rotation.Value;
                sb.Append(",\"quaternion\":[").Append(Number(q.x)).Append(',').Append(Number(q.y)).Append(',')
                  .Append(Number(q.z)).Append(',').Append(Number(q.w)).Append(']');
            }
            return sb.Append('}').ToString();
        }
    }

    // ---- the HTTP side --------------------------------------------------------------------------------------

    public class PackseqClient
    {
        public string baseUrl;
        public string token;                     // empty if the server runs without --token
        public int timeoutSeconds;

        public PackseqClient(string baseUrl, string token, int timeoutSeconds = 5)
        {
            this.baseUrl = baseUrl;
            this.token = token;
            this.timeoutSeconds = timeoutSeconds;
        }

        // One JSON request; calls exactly one of onSuccess (with the body, "" for a 204) or onError.
        // UnityWebRequest.Post(url, string) would send a form, so the request is built by hand.
        public IEnumerator Send(string method, string path, string json, Action<string> onSuccess, Action<PackseqError> onError)
        {
            using (var request = new UnityWebRequest(baseUrl.TrimEnd('/') + path, method))
            {
                if (json != null)
                {
                    request.uploadHandler = new UploadHandlerRaw(Encoding.UTF8.GetBytes(json));
                    request.SetRequestHeader("Content-Type", "application/json");   // else 415
                }
                request.downloadHandler = new DownloadHandlerBuffer();
                if (!string.IsNullOrEmpty(token)) request.SetRequestHeader("Authorization", "Bearer " + token);
                request.timeout = timeoutSeconds;

                UnityWebRequestAsyncOperation operation = null;
                string refused = null;
                try { operation = request.SendWebRequest(); }
                catch (InvalidOperationException e) { refused = e.Message; }   // Unity 2022+: "Insecure connection not allowed"
                if (refused != null)
                {
                    onError(new PackseqError(0, "insecure_connection", refused
                        + " (http:// needs Project Settings > Player > Other Settings > Allow downloads over HTTP)"));
                    yield break;
                }
                yield return operation;

                string text = request.downloadHandler != null ? request.downloadHandler.text : "";
                if (request.result == UnityWebRequest.Result.Success) onSuccess(text ?? "");
                else onError(PackseqError.From(request.responseCode, text, request.error));
            }
        }
    }
}
