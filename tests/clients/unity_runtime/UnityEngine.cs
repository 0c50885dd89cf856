// A minimal working stand-in for the part of Unity the scripts in clients/unity/ use, so that Mono can run
// PackingSequencer against a real `packseq serve` (tests/clients/test_unity_episode.py): GameObjects with
// children and renderers, transforms with position and rotation, coroutines stepped by Runtime.Run (nested
// IEnumerators, WaitForSeconds in real time, AsyncOperations). Same surface as clients/unity/stubs/.
using System;
using System.Collections;
using System.Collections.Generic;
using System.Diagnostics;

namespace UnityEngine
{
    public class Object
    {
        public string name { get; set; }
    }

    public class Component : Object
    {
        internal GameObject owner;
        public Transform transform { get { return owner.transform; } }
        public GameObject gameObject { get { return owner; } }
        public T GetComponent<T>() { return owner.GetComponent<T>(); }
        public T GetComponentInChildren<T>() { return owner.GetComponentInChildren<T>(); }
        public T[] GetComponentsInChildren<T>() { return owner.GetComponentsInChildren<T>(); }
    }

    public class Behaviour : Component
    {
        public bool enabled { get; set; }
    }

    public class YieldInstruction { }

    public sealed class Coroutine : YieldInstruction { }

    public sealed class WaitForSeconds : YieldInstruction
    {
        internal readonly double seconds;
        public WaitForSeconds(float seconds) { this.seconds = seconds; }
    }

    public class AsyncOperation : YieldInstruction
    {
        public bool isDone { get { return true; } }   // requests complete synchronously here
    }

    // Steps every started coroutine once per "frame" until all have finished (or the time limit passes).
    public static class Runtime
    {
        class Routine
        {
            public readonly Stack<IEnumerator> stack = new Stack<IEnumerator>();
            public double wakeAt;
        }

        static readonly List<Routine> routines = new List<Routine>();
        static readonly Stopwatch clock = Stopwatch.StartNew();
        public static double Now { get { return clock.Elapsed.TotalSeconds; } }

        // As in Unity, a started coroutine runs at once up to its first yield.
        internal static void Start(IEnumerator routine)
        {
            var r = new Routine();
            r.stack.Push(routine);
            routines.Add(r);
            Step(r);
        }

        // Runs one routine until it yields something to wait for (a frame, a time, an operation) or ends.
        static void Step(Routine r)
        {
            while (r.stack.Count > 0)
            {
                IEnumerator top = r.stack.Peek();
                if (!top.MoveNext()) { r.stack.Pop(); continue; }
                object yielded = top.Current;
                if (yielded is IEnumerator) { r.stack.Push((IEnumerator)yielded); continue; }
                if (yielded is WaitForSeconds) r.wakeAt = Now + ((WaitForSeconds)yielded).seconds;
                return;
            }
            routines.Remove(r);
        }

        public static void Run(double limitSeconds)
        {
            double until = Now + limitSeconds;
            while (routines.Count > 0)
            {
                if (Now > until) throw new TimeoutException(routines.Count + " coroutines still running");
                foreach (Routine r in routines.ToArray()) if (r.wakeAt <= Now) Step(r);
                System.Threading.Thread.Sleep(1);
            }
        }

        public static void Wait(double seconds)
        {
            System.Threading.Thread.Sleep((int)(seconds * 1000));
        }
    }

    public class MonoBehaviour : Behaviour
    {
        public Coroutine StartCoroutine(IEnumerator routine) { Runtime.Start(routine); return new Coroutine(); }
        public void StopCoroutine(Coroutine routine) { }
    }

    public sealed class GameObject : Object
    {
        readonly List<Component> components = new List<Component>();
        internal readonly List<GameObject> children = new List<GameObject>();
        public readonly Transform transformComponent;

        public GameObject(string name)
        {
            this.name = name;
            activeSelf = true;
            transformComponent = AddComponent<Transform>();
        }

        public Transform transform { get { return transformComponent; } }
        public bool activeSelf { get; private set; }
        public void SetActive(bool value) { activeSelf = value; }

        public T AddComponent<T>() where T : Component, new()
        {
            var c = new T();
            c.owner = this;
            c.name = name;
            components.Add(c);
            return c;
        }

        public void AddChild(GameObject child) { children.Add(child); }

        public T GetComponent<T>()
        {
            foreach (Component c in components) if (c is T) return (T)(object)c;
            return default(T);
        }

        public T GetComponentInChildren<T>()
        {
            T[] all = GetComponentsInChildren<T>();
            return all.Length > 0 ? all[0] : default(T);
        }

        public T[] GetComponentsInChildren<T>()
        {
            var found = new List<T>();
            Collect(found);
            return found.ToArray();
        }

        void Collect<T>(List<T> found)
        {
            foreach (Component c in components) if (c is T) found.Add((T)(object)c);
            foreach (GameObject child in children) child.Collect(found);
        }
    }

    public class Transform : Component
    {
        public Vector3 position { get; set; }
        public Quaternion rotation { get; set; }

        public Transform() { rotation = Quaternion.identity; }

        public Vector3 InverseTransformPoint(Vector3 point)   // scale 1
        {
            var d = new Vector3(point.x - position.x, point.y - position.y, point.z - position.z);
            return Quaternion.Inverse(rotation).Rotate(d);
        }

        public Vector3 TransformPoint(Vector3 point)          // scale 1
        {
            Vector3 r = rotation.Rotate(point);
            return new Vector3(position.x + r.x, position.y + r.y, position.z + r.z);
        }

        public void SetPositionAndRotation(Vector3 position, Quaternion rotation)
        {
            this.position = position;
            this.rotation = rotation;
        }
    }

    // No physics here: a body keeps the velocity it was given, so a test can see that it was stopped.
    public class Rigidbody : Component
    {
        public bool isKinematic { get; set; }
        public Vector3 velocity { get; set; }
        public Vector3 angularVelocity { get; set; }
    }

    public class Renderer : Component
    {
        public MaterialPropertyBlock block;                   // what SetPropertyBlock last set (null = none)

        public void GetPropertyBlock(MaterialPropertyBlock properties)
        {
            properties.Clear();
            if (block != null) foreach (var kv in block.colors) properties.colors[kv.Key] = kv.Value;
        }

        public void SetPropertyBlock(MaterialPropertyBlock properties)
        {
            if (properties == null) { block = null; return; }
            block = new MaterialPropertyBlock();
            foreach (var kv in properties.colors) block.colors[kv.Key] = kv.Value;
        }
    }

    public sealed class MaterialPropertyBlock
    {
        internal readonly Dictionary<string, Color> colors = new Dictionary<string, Color>();
        public void SetColor(string name, Color value) { colors[name] = value; }
        public void Clear() { colors.Clear(); }
    }

    public struct Vector3
    {
        public float x, y, z;
        public Vector3(float x, float y, float z) { this.x = x; this.y = y; this.z = z; }
        public static Vector3 zero { get { return new Vector3(0f, 0f, 0f); } }
    }

    public struct Quaternion
    {
        public float x, y, z, w;
        public Quaternion(float x, float y, float z, float w) { this.x = x; this.y = y; this.z = z; this.w = w; }
        public static Quaternion identity { get { return new Quaternion(0f, 0f, 0f, 1f); } }
        public static Quaternion Inverse(Quaternion q) { return new Quaternion(-q.x, -q.y, -q.z, q.w); }

        public static Quaternion operator *(Quaternion a, Quaternion b)
        {
            return new Quaternion(
                a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
                a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
                a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
                a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z);
        }

        internal Vector3 Rotate(Vector3 v)
        {
            Quaternion r = this * new Quaternion(v.x, v.y, v.z, 0f) * Inverse(this);
            return new Vector3(r.x, r.y, r.z);
        }
    }

    public struct Color
    {
        public float r, g, b, a;
        public Color(float r, float g, float b, float a) { this.r = r; this.g = g; this.b = b; this.a = a; }
        public static Color yellow { get { return new Color(1f, 0.92156863f, 0.015686275f, 1f); } }
        public static Color operator *(Color c, float f) { return new Color(c.r * f, c.g * f, c.b * f, c.a * f); }
    }

    public static class Debug
    {
        public static void Log(object message) { Console.WriteLine("log\t" + message); }
        public static void LogWarning(object message) { Console.WriteLine("warning\t" + message); }
        public static void LogError(object message) { Console.WriteLine("error\t" + message); }
    }

    [AttributeUsage(AttributeTargets.Field, AllowMultiple = true)]
    public class HeaderAttribute : Attribute
    {
        public HeaderAttribute(string header) { }
    }

    [AttributeUsage(AttributeTargets.Field)]
    public class TooltipAttribute : Attribute
    {
        public TooltipAttribute(string tooltip) { }
    }

    [AttributeUsage(AttributeTargets.Field)]
    public sealed class SerializeField : Attribute { }
}
