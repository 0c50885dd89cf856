// Runs clients/unity/PackingSequencer.cs under Mono (with tests/clients/unity_runtime/ standing in for Unity)
// against a real packseq serve, and prints what happened as "label<TAB>value" lines for
// tests/clients/test_unity_episode.py. Scenarios: queue (a placement before the session exists), expiry (the
// session expires mid-episode), nullheight (no box: heights sent as null).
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
        sequencer.box = scenario == "nullheight" ? null : box;
        sequencer.NextChanged += next => Console.WriteLine("next\t" + string.Join(",", next) + "\ttinted\t" + Tinted());
        sequencer.Finished += () => { finished = true; Console.WriteLine("finished"); };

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
