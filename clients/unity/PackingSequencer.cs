// One packing episode driven by packseq serve: start a session, highlight next[0], report each placement,
// finish; optionally mark the service's suggested pose for next[0], or move the object there. Placements made
// before the session exists are queued; a session that expired while idle is re-created with the same seed and
// the placements so far are replayed.
// Part of packseq (clients/unity/); docs/unity.md explains the set-up. Needs PackseqClient.cs.
using System;
using System.Collections;
using System.Collections.Generic;
using UnityEngine;

namespace Packseq
{
    public class PackingSequencer : MonoBehaviour
    {
        [Header("Service")]
        public string baseUrl = "http://127.0.0.1:8000";    // on a standalone headset: the PC's LAN address
        public string token = "";                            // empty if the server runs without --token
        [Tooltip("Empty = the served model's default (GET /v1/model, defaults.method); or beam, beam-3, beam-n, greedy, sample, random, a model family")]
        public string method = "";
        [Tooltip("Longest chunk of one prediction: 3 = Beam-3 (the service's default), 0 = no limit (Beam-N)")]
        public int maxLength = 3;
        [Tooltip("Box-normalised height at or above which a placement ends the chunk (stack detection; the service's default is 0.8)")]
        public float stackHeight = 0.8f;
        public int timeoutSeconds = 5;

        [Header("Box frame")]
        public Transform box;                                // the packing box; none = heights are sent as null
        public float boxFloorY = 0f;                         // local y of the box floor (0 if the pivot is at the floor centre)
        public float boxInnerHeight = 0.1637639f;            // inner height in the box's local units (BoxED box, metres)
        [Tooltip("Also send where each object went (box frame, metres) for the service's placement suggestions; needs a server with placement poses")]
        public bool sendPose = false;

        [Header("Highlight")]
        public Color highlightColor = new Color(1f, 0.85f, 0.2f, 1f);

        [Header("Pose")]
        [Tooltip("Move next[0] to the service's suggested pose and report it placed, so the episode packs itself (a demo, a robot); needs the box and a server whose model has a placement section")]
        public bool moveToSuggestion = false;
        [Tooltip("Seconds the highlight shows before moveToSuggestion moves the object")]
        public float moveDelaySeconds = 0.5f;
        [Tooltip("Optional marker (a ghost, an outline) put at the suggested pose of next[0], hidden while there is none; the participant still packs")]
        public Transform suggestionMarker;

        public event Action<string[]> NextChanged;           // the new `next` after every answer
        public event Action<Suggestion> SuggestionChanged;   // where to put next[0], when the server suggests it
        public event Action Finished;

        public string SessionId { get { return sessionId; } }
        public GameObject Highlighted { get { return highlighted; } }   // the scene object for next[0], or null
        public bool Busy { get { return starting || pumping; } }

        class Placement
        {
            public GameObject obj;
            public float? height;
            public Vector3? position;
            public Quaternion? rotation;
            public string key;                               // canonical key, known once the session exists
            public bool unconfirmed;                         // sent, but the answer was lost: read the session before resending
        }

        PackseqClient client;
        string sessionId;
        bool starting, pumping;
        bool replaying;                                      // re-creating an expired session: its answers are old states
        int shownCount;                                      // answers shown so far: a delayed move checks it is still current
        bool warnedNoBox, warnedNoSuggestion;
        string[] episodeNames = new string[0];
        long? seed;
        int remainingCount;                                  // objects left after the last answer
        // Canonical key ("003 cracker box") -> the scene objects with that key still on the table.
        readonly Dictionary<string, List<GameObject>> onTableByKey = new Dictionary<string, List<GameObject>>();
        readonly Dictionary<GameObject, string> keyOf = new Dictionary<GameObject, string>();
        readonly Queue<Placement> pending = new Queue<Placement>();
        readonly List<Placement> reported = new List<Placement>();
        List<GameObject> episodeObjects = new List<GameObject>();
        GameObject highlighted;
        MaterialPropertyBlock block;

        // Any spelling the catalogue knows is fine; Unity calls instances "003 cracker box(Clone)", so drop that.
        static string ObjectName(GameObject go) { return go.name.Replace("(Clone)", "").Trim(); }

        // Box-normalised height of an object's origin: 0 on the floor of the box, 1 at its rim (BoxED, Fig. 4.4).
        public float BoxHeight(Transform obj)
        {
            Vector3 local = box.InverseTransformPoint(obj.position);
            return (local.y - boxFloorY) / boxInnerHeight;
        }

        // Where a suggestion is in the world. The service's box frame is the box's local frame (pivot at the centre
        // of the floor, or boxFloorY says where the floor is; x along the width; scale 1) and its quaternion is
        // [x, y, z, w] of the object-to-box rotation, so: the inverse of what sendPose sends.
        public bool SuggestedPose(Suggestion suggestion, out Vector3 position, out Quaternion rotation)
        {
            position = Vector3.zero;
            rotation = Quaternion.identity;
            if (box == null || suggestion == null || !suggestion.IsSet) return false;
            float[] p = suggestion.position, q = suggestion.quaternion;
            if (q == null || q.Length != 4) return false;
            position = box.TransformPoint(new Vector3(p[0], p[1] + boxFloorY, p[2]));
            rotation = box.rotation * new Quaternion(q[0], q[1], q[2], q[3]);
            return true;
        }

        // 1. Start a session with the objects on the table (also: StartCoroutine(sequencer.StartEpisode(list))).
        public void Begin(List<GameObject> onTable) { StartCoroutine(StartEpisode(onTable)); }

        public IEnumerator StartEpisode(List<GameObject> onTable)
        {
            if (Busy)
            {
                Debug.LogWarning("packseq: the last episode is still starting or reporting a placement; StartEpisode ignored");
                yield break;
            }
            client = new PackseqClient(baseUrl, token, timeoutSeconds);
            sessionId = null;
            seed = null;
            pending.Clear();
            reported.Clear();
            warnedNoBox = warnedNoSuggestion = false;
            keyOf.Clear();
            onTableByKey.Clear();
            episodeObjects = new List<GameObject>(onTable);
            episodeNames = new string[onTable.Count];
            for (int i = 0; i < onTable.Count; i++) episodeNames[i] = ObjectName(onTable[i]);
            yield return CreateSession();
            if (sessionId != null && pending.Count > 0 && !pumping) StartCoroutine(Pump());
        }

        // 3. Call this when an object has settled in the box; any time, even before the session reply arrives.
        public void OnPlaced(GameObject obj)
        {
            OnPlaced(obj, box != null ? BoxHeight(obj.transform) : (float?)null);
        }

        // The same with the height given: null = not measured (the service then skips stack detection for it).
        public void OnPlaced(GameObject obj, float? height)
        {
            var placement = new Placement { obj = obj, height = height };
            if (sendPose && box != null)   // measured now, where the object settled, not when the request goes out
            {
                Vector3 local = box.InverseTransformPoint(obj.transform.position);
                placement.position = new Vector3(local.x, local.y - boxFloorY, local.z);
                placement.rotation = Quaternion.Inverse(box.rotation) * obj.transform.rotation;
            }
            pending.Enqueue(placement);
            if (sessionId != null && !pumping && !starting) StartCoroutine(Pump());
        }

        IEnumerator CreateSession()
        {
            starting = true;
            SessionReply reply = null;
            PackseqError error = null;
            string body = PackseqJson.SessionCreate(episodeNames, method, maxLength, stackHeight, seed);
            for (int attempt = 1; ; attempt++)
            {
                yield return client.Send("POST", "/v1/sessions", body, json => reply = Parse<SessionReply>(json), e => error = e);
                // No connection (the server is starting, or the network dropped): try again after 1, 2, 3 s. At
                // worst the server got a request whose answer was lost and keeps one unused session until it expires.
                if (reply != null || error == null || !error.IsConnectionError || attempt > 3) break;
                Debug.LogWarning(error + "; trying again in " + attempt + " s");
                error = null;
                yield return new WaitForSeconds(attempt);
            }
            starting = false;
            if (reply == null || string.IsNullOrEmpty(reply.id) || reply.remaining == null)
            {
                Debug.LogError(error != null ? error.ToString() : "packseq: POST /v1/sessions answered something unexpected");
                yield break;
            }
            if (keyOf.Count == 0)
            {
                // The first "remaining" holds the canonical key of each object, in the order they were sent.
                for (int i = 0; i < episodeObjects.Count && i < reply.remaining.Length; i++)
                {
                    string key = reply.remaining[i];
                    keyOf[episodeObjects[i]] = key;
                    if (!onTableByKey.ContainsKey(key)) onTableByKey[key] = new List<GameObject>();
                    onTableByKey[key].Add(episodeObjects[i]);
                }
            }
            if (reply.options != null) seed = reply.options.seed;
            remainingCount = reply.remaining.Length;
            sessionId = reply.id;
            Show(reply.next, reply.suggestion);
        }

        // Sends the queued placements one at a time, in the order they happened.
        IEnumerator Pump()
        {
            pumping = true;
            while (pending.Count > 0 && sessionId != null)
            {
                Placement placement = pending.Peek();
                string key;
                if (!keyOf.TryGetValue(placement.obj, out key))
                {
                    Debug.LogWarning("packseq: " + placement.obj.name + " was not on the table when the episode started; ignored");
                    pending.Dequeue();
                    continue;
                }
                placement.key = key;
                PlacedReply reply = null;
                PackseqError error = null;
                if (!placement.unconfirmed) yield return SendPlacement(placement, r => reply = r, e => error = e);
                if (placement.unconfirmed || (reply == null && error.IsConnectionError))
                {
                    // The request may have reached the server before the connection broke: sending it again could
                    // place a second copy. Read the session back instead, and send it again only if it was not applied.
                    placement.unconfirmed = true;
                    bool? applied = null;
                    yield return WasApplied(v => applied = v);
                    if (applied == null)
                    {
                        Debug.LogError(error + " (placement of " + key + " not confirmed yet; checked again at the next OnPlaced)");
                        break;
                    }
                    placement.unconfirmed = false;
                    if (applied == false) continue;                // it did not arrive: send it again
                    reply = lastRead;                              // it arrived: go on from the session as read
                }
                if (reply != null)
                {
                    pending.Dequeue();
                    reported.Add(placement);
                    remainingCount = reply.remaining != null ? reply.remaining.Length : remainingCount - 1;
                    List<GameObject> left;
                    if (onTableByKey.TryGetValue(key, out left)) left.Remove(placement.obj);
                    Show(reply.next, reply.suggestion);
                    if (reply.done) { StartCoroutine(Finish()); break; }
                }
                else if (error.IsSessionGone)
                {
                    Debug.LogWarning("packseq: " + error.message + "; starting it again and replaying " + reported.Count + " placements");
                    yield return Recreate();
                    if (sessionId == null) break;                  // could not re-create it: logged
                }
                else
                {
                    Debug.LogError(error + " (placement of " + key + " dropped)");
                    pending.Dequeue();
                }
            }
            pumping = false;
        }

        PlacedReply lastRead;

        // Whether the placement in flight reached the session: one object fewer left than after the last answer.
        // Reads the session after 1, 2 and 3 s; null if it cannot be read at all.
        IEnumerator WasApplied(Action<bool?> onResult)
        {
            for (int attempt = 1; attempt <= 3; attempt++)
            {
                yield return new WaitForSeconds(attempt);
                SessionReply state = null;
                PackseqError error = null;
                yield return client.Send("GET", "/v1/sessions/" + sessionId, null,
                    json => state = Parse<SessionReply>(json), e => error = e);
                if (state != null && state.remaining != null)
                {
                    bool applied = state.remaining.Length == remainingCount - 1;
                    lastRead = new PlacedReply { next = state.next, remaining = state.remaining, done = state.done, suggestion = state.suggestion };
                    onResult(applied);
                    yield break;
                }
                if (error != null && error.IsSessionGone) { onResult(false); yield break; }   // re-created on the next send
                if (attempt < 3) Debug.LogWarning(error + "; reading the session again in " + (attempt + 1) + " s");
            }
            onResult(null);
        }

        IEnumerator SendPlacement(Placement p, Action<PlacedReply> onReply, Action<PackseqError> onError)
        {
            string body = PackseqJson.Placed(p.key, p.height, p.position, p.rotation);
            PlacedReply reply = null;
            PackseqError error = null;
            yield return client.Send("POST", "/v1/sessions/" + sessionId + "/placed", body,
                json => reply = Parse<PlacedReply>(json), e => error = e);
            if (reply != null && reply.next != null) onReply(reply);
            else onError(error ?? new PackseqError(200, "unexpected_answer", "the placement's answer is not the service's"));
        }

        // A session that expired (or a server restarted without its session store): the same objects, options
        // and seed, then every placement reported so far, so the new session is where the old one was.
        IEnumerator Recreate()
        {
            replaying = true;                                // its answers are states already shown: nothing moves
            yield return RecreateAndReplay();
            replaying = false;
        }

        IEnumerator RecreateAndReplay()
        {
            sessionId = null;
            yield return CreateSession();
            if (sessionId == null) yield break;
            foreach (Placement done in reported)
            {
                PackseqError error = null;
                PlacedReply reply = null;
                yield return SendPlacement(done, r => reply = r, e => error = e);
                if (reply == null)
                {
                    Debug.LogError(error + " (while replaying " + done.key + "; the episode cannot continue)");
                    sessionId = null;
                    yield break;
                }
                remainingCount = reply.remaining != null ? reply.remaining.Length : remainingCount - 1;
                Show(reply.next, reply.suggestion);
            }
        }

        // 4. Finish: free the session (the server keeps at most --max-sessions, and expires idle ones).
        IEnumerator Finish()
        {
            string id = sessionId;
            sessionId = null;
            Highlight(null);
            yield return client.Send("DELETE", "/v1/sessions/" + id, null, _ => Debug.Log("packseq: episode done"),
                e => Debug.LogWarning(e.ToString()));
            if (Finished != null) Finished();
        }

        void Show(string[] next, Suggestion suggestion)
        {
            next = next ?? new string[0];
            shownCount++;
            Highlight(next);
            if (suggestion != null && !suggestion.IsSet) suggestion = null;
            if (suggestionMarker != null) Mark(suggestion);
            if (NextChanged != null) NextChanged(next);
            if (SuggestionChanged != null && suggestion != null) SuggestionChanged(suggestion);
            if (moveToSuggestion && !replaying && highlighted != null)
                StartCoroutine(MoveToSuggestion(highlighted, suggestion, shownCount));
        }

        void Mark(Suggestion suggestion)
        {
            Vector3 position;
            Quaternion rotation;
            bool shown = SuggestedPose(suggestion, out position, out rotation);
            if (shown) suggestionMarker.SetPositionAndRotation(position, rotation);
            suggestionMarker.gameObject.SetActive(shown);
        }

        // moveToSuggestion: once the highlight has shown for moveDelaySeconds, put the object at the suggested pose
        // and report it, unless the episode moved on meanwhile (another answer, or the object reported by hand).
        IEnumerator MoveToSuggestion(GameObject obj, Suggestion suggestion, int shownAt)
        {
            if (moveDelaySeconds > 0f) yield return new WaitForSeconds(moveDelaySeconds);
            if (shownAt != shownCount || obj != highlighted || sessionId == null) yield break;
            foreach (Placement p in pending) if (p.obj == obj) yield break;
            if (box == null)
            {
                if (!warnedNoBox) Debug.LogWarning("packseq: moveToSuggestion needs the box (the pose is in its frame); nothing is moved");
                warnedNoBox = true;
                yield break;
            }
            Vector3 position;
            Quaternion rotation;
            string key;
            if (!keyOf.TryGetValue(obj, out key) || suggestion == null || suggestion.@object != key
                || !SuggestedPose(suggestion, out position, out rotation))
            {
                if (!warnedNoSuggestion) Debug.LogWarning("packseq: moveToSuggestion: the server suggests no pose for "
                    + (key ?? obj.name) + " (does its model have a placement section? GET /v1/model); nothing is moved");
                warnedNoSuggestion = true;
                yield break;
            }
            // A rigidbody would fall or be pushed off the pose: stop it and make it kinematic (set isKinematic back
            // to false to hand it to the physics again).
            Rigidbody body = obj.GetComponent<Rigidbody>();
            if (body != null)
            {
                if (!body.isKinematic)
                {
#if UNITY_6000_0_OR_NEWER
                    body.linearVelocity = Vector3.zero;              // Unity 6 renamed velocity
#else
                    body.velocity = Vector3.zero;
#endif
                    body.angularVelocity = Vector3.zero;
                }
                body.isKinematic = true;
            }
            obj.transform.SetPositionAndRotation(position, rotation);
            OnPlaced(obj);
        }

        // 2. Highlight what to pack now: one of the scene objects whose key is next[0]. Every renderer below the
        // object is tinted through a MaterialPropertyBlock, so no material is copied (Renderer.material would
        // instantiate one per call) and meshes on child objects are found too.
        void Highlight(string[] next)
        {
            if (highlighted != null) Tint(highlighted, false);
            highlighted = null;
            List<GameObject> candidates;
            if (next == null || next.Length == 0 || !onTableByKey.TryGetValue(next[0], out candidates)) return;
            if (candidates.Count == 0) return;
            highlighted = candidates[0];
            Tint(highlighted, true);
        }

        void Tint(GameObject go, bool on)
        {
            if (block == null) block = new MaterialPropertyBlock();
            foreach (Renderer r in go.GetComponentsInChildren<Renderer>())
            {
                if (!on) { r.SetPropertyBlock(null); continue; }
                r.GetPropertyBlock(block);
                block.SetColor("_Color", highlightColor);       // built-in render pipeline (Standard shader)
                block.SetColor("_BaseColor", highlightColor);   // URP / HDRP Lit
                r.SetPropertyBlock(block);
            }
        }

        static T Parse<T>(string json) where T : class
        {
            try { return JsonUtility.FromJson<T>(json); }
            catch (Exception) { return null; }
        }
    }
}
