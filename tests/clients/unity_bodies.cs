// Prints what clients/unity/PackseqClient.cs writes and reads, one "label<TAB>value" line each, under a
// culture that writes decimal commas; tests/clients/test_unity_scripts.py sends the bodies to a real server.
using System;
using System.Globalization;
using System.Threading;
using Packseq;
using UnityEngine;

static class UnityBodies
{
    static void Main()
    {
        Thread.CurrentThread.CurrentCulture = new CultureInfo("de-DE");
        var objects = new[] { "cracker box", "Banana", "025 mug" };
        Line("session_default", PackseqJson.SessionCreate(objects, "", 3, 0.8f, null));
        Line("session_options", PackseqJson.SessionCreate(objects, "Beam-3", 0, 0.5f, 1234567890123456789L));
        Line("placed_null", PackseqJson.Placed("003 cracker box", null, null, null));
        Line("placed_height", PackseqJson.Placed("011 banana", 0.25f, null, null));
        Line("placed_nan", PackseqJson.Placed("025 mug", float.NaN, null, null));
        Line("placed_pose", PackseqJson.Placed("025 mug", 0.85f, new Vector3(0.01f, 0.05f, -0.125f), new Quaternion(0f, 0.7071068f, 0f, 0.7071068f)));
        Line("quoted", PackseqJson.Quote("a\"b\\c\n\t\u0001é"));
        Line("error_html", PackseqError.From(502, "<html><body>Bad gateway</body></html>", "HTTP/1.1 502 Bad Gateway").code);
        Line("error_truncated", PackseqError.From(500, "{\"error\": {\"co", "HTTP/1.1 500 Internal Server Error").code);
        Line("error_none", PackseqError.From(0, "", "Cannot connect to destination host").ToString());
    }

    static void Line(string label, string value) { Console.WriteLine(label + "\t" + value); }
}
