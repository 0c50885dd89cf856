// Runs clients/unity/PackingSequencer.cs under Mono (with tests/clients/unity_runtime/ standing in for Unity)
// against a real packseq serve, and prints what happened as "label<TAB>value" lines for
// tests/clients/test_unity_episode.py. Scenarios: queue (a placement before the session exists), expiry (the
// session expires mid-episode), nullheight (no box: heights sent as null), move (moveToSuggestion and a marker,
// with a box moved, tilted and its floor off the pivot: prints the suggestions and where everything ended),
// movenobox (moveToSuggestion without a box; move against a server without suggestions is the same).
using System;
using System.Collections.Generic;
using Packseq;
using UnityEngine;

static class UnityEpisode
{
    static readonly float[] Heights = { 0.2f, 0.9f, 0.35f, 0.5f, 0.1f };
    static int placedCount;
    static bool finished;
    static List<GameObject> table;
    static Transform box;

    static int Main(string[] args)
    {
        string url = args[0], scenario = args[1];
        var boxObject = new GameObject("box");
        box = boxObject.transform;
        box.position = new Vector3(1f, 0.5f, 2f);
        box.rotation = new Quaternion(0f, 0.70710677f, 0f, 0.70710677f);   // turned 90 degrees about y

        table = new List<GameObject>();
        var cracker = new GameObject("003 cracker box(Clone)");
        var mesh = new GameObject("cracker mesh");
        mesh.AddComponent<Renderer>();
        cracker.AddChild(mesh);                                            // the mesh is on a child
        table.Add(cracker);
        foreach (string name in new[] { "banana", "mug", "sugar box" })
        {
            var go = new GameObject(name);
            go.AddComponent<Renderer>();
            table.Add(go);
        }

        var sequencer = new GameObject("sequencer").AddComponent<PackingSequencer>();
        sequencer.baseUrl = url;
        sequencer.method = "beam";
        sequencer.box = scenario == "nullheight" || scenario == "movenobox" ? null : box;
        sequencer.NextChanged += next => Console.WriteLine("next\t" + string.Join(",", next) + "\ttinted\t" + Tinted());
        sequencer.Finished += () => { finished = true; Console.WriteLine("finished"); };
        if (scenario == "move" || scenario == "movenobox") return Move(sequencer);

        sequencer.Begin(table);
        if (scenario == "queue") Place(sequencer, table[1]);             // before the session reply is read
        Runtime.Run(30);
        Console.WriteLine("session\t" + sequencer.SessionId);

        if (scenario == "nullheight")
        {
            Place(sequencer, Highlighted());
            sequencer.OnPlaced(table[2], 0.3f);
            Runtime.Run(30);
            Console.WriteLine("session\t" + sequencer.SessionId);
            return 0;
        }
        while (!finished)
        {
            GameObject next = Highlighted();
            if (next == null || placedCount > 12) { Console.WriteLine("stuck"); return 1; }
            if (scenario == "expiry" && placedCount == 1) Runtime.Wait(2.5);  // the server expires idle sessions after 1 s
            Place(sequencer, next);
            Runtime.Run(60);
        }
        return 0;
    }

    // The episode packs itself: every object is moved to its suggested pose and reported by the sequencer.
    static int Move(PackingSequencer sequencer)
    {
        box.position = new Vector3(0.4f, 0.8f, -1.3f);
        box.rotation = new Quaternion(0.1441268f, 0.72063399f, 0.2161902f, 0.64278761f);   // 100 deg about (0.2, 1, 0.3)
        sequencer.boxFloorY = 0.02f;                                       // the floor 2 cm above the pivot
        sequencer.moveToSuggestion = true;
        sequencer.moveDelaySeconds = 0.05f;
        sequencer.sendPose = true;
        var marker = new GameObject("marker");
        sequencer.suggestionMarker = marker.transform;
        foreach (GameObject go in table)
        {
            Rigidbody body = go.AddComponent<Rigidbody>();
            body.velocity = new Vector3(0f, -1f, 0f);                       // falling when it is picked up
            body.angularVelocity = new Vector3(0.5f, 0f, 0f);
        }
        sequencer.SuggestionChanged += s => Console.WriteLine("suggestion\t" + s.@object + "\t" + Floats(s.position)
            + "\t" + Floats(s.quaternion) + "\tmarker\t" + Pose(marker.transform) + "\t" + marker.activeSelf);
        Console.WriteLine("box\t" + Pose(box) + "\t" + F(sequencer.boxFloorY));
        sequencer.Begin(table);
        Runtime.Run(60);
        if (!finished)                                                     // nothing moved (no box, no suggestions)
        {
            sequencer.sendPose = false;                                    // the mug stays where it is, outside the box
            sequencer.OnPlaced(table[2], 0.3f);                            // by hand: another answer, another try
            Runtime.Run(30);
        }
        Console.WriteLine("marker_end\t" + marker.activeSelf);
        foreach (GameObject go in table)
        {
            Rigidbody body = go.GetComponent<Rigidbody>();
            Console.WriteLine("pose\t" + go.name + "\t" + Pose(go.transform) + "\t" + body.isKinematic + "\t"
                + Floats(body.velocity) + "\t" + Floats(body.angularVelocity));
        }
        return 0;
    }

    static string F(float v) { return v.ToString("R", System.Globalization.CultureInfo.InvariantCulture); }

    static string Floats(params float[] values)
    {
        var parts = new string[values.Length];
        for (int i = 0; i < values.Length; i++) parts[i] = F(values[i]);
        return string.Join(",", parts);
    }

    static string Floats(Vector3 v) { return Floats(v.x, v.y, v.z); }

    static string Pose(Transform t)
    {
        return Floats(t.position) + "\t" + Floats(t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w);
    }

    // Puts an object into the box at the next test height and reports it.
    static void Place(PackingSequencer sequencer, GameObject obj)
    {
        float h = Heights[placedCount++ % Heights.Length];
        Vector3 local = new Vector3(0.05f, h * sequencer.boxInnerHeight, -0.03f);
        Vector3 turned = RotateY90(local);
        obj.transform.position = new Vector3(box.position.x + turned.x, box.position.y + turned.y, box.position.z + turned.z);
        Console.WriteLine("placed\t" + obj.name + "\t" + h.ToString("R", System.Globalization.CultureInfo.InvariantCulture));
        sequencer.OnPlaced(obj);
    }

    static Vector3 RotateY90(Vector3 v) { return new Vector3(v.z, v.y, -v.x); }

    static GameObject Highlighted()
    {
        foreach (GameObject go in table)
            foreach (Renderer r in go.GetComponentsInChildren<Renderer>())
                if (r.block != null) return go;
        return null;
    }

    static string Tinted()
    {
        var names = new List<string>();
        foreach (GameObject go in table)
            foreach (Renderer r in go.GetComponentsInChildren<Renderer>())
                if (r.block != null) names.Add(go.name + "/" + r.name);
        return string.Join(",", names.ToArray());
    }
}
