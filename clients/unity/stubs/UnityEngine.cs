// Compile-only stand-ins for the part of Unity's API the scripts in clients/unity/ use, so that CI can check
// them with Mono's compiler (mcs) without Unity. Signatures follow the Unity scripting reference (2020.3+);
// bodies do nothing useful. Not shipped to Unity projects: copy only the scripts one folder up.
using System;
using System.Collections;

namespace UnityEngine
{
    public class Object
    {
        public string name { get; set; }
    }

    public class Component : Object
    {
        public Transform transform { get { throw new NotImplementedException(); } }
        public GameObject gameObject { get { throw new NotImplementedException(); } }
        public T GetComponent<T>() { throw new NotImplementedException(); }
        public T GetComponentInChildren<T>() { throw new NotImplementedException(); }
        public T[] GetComponentsInChildren<T>() { throw new NotImplementedException(); }
    }

    public class Behaviour : Component
    {
        public bool enabled { get; set; }
    }

    public class YieldInstruction { }

    public sealed class Coroutine : YieldInstruction { }

    public sealed class WaitForSeconds : YieldInstruction
    {
        public WaitForSeconds(float seconds) { }
    }

    public class AsyncOperation : YieldInstruction
    {
        public bool isDone { get { throw new NotImplementedException(); } }
    }

    public class MonoBehaviour : Behaviour
    {
        public Coroutine StartCoroutine(IEnumerator routine) { throw new NotImplementedException(); }
        public void StopCoroutine(Coroutine routine) { }
    }

    public sealed class GameObject : Object
    {
        public Transform transform { get { throw new NotImplementedException(); } }
        public bool activeSelf { get { throw new NotImplementedException(); } }
        public void SetActive(bool value) { }
        public T GetComponent<T>() { throw new NotImplementedException(); }
        public T GetComponentInChildren<T>() { throw new NotImplementedException(); }
        public T[] GetComponentsInChildren<T>() { throw new NotImplementedException(); }
    }

    public class Transform : Component
    {
        public Vector3 position { get; set; }
        public Quaternion rotation { get; set; }
        public Vector3 InverseTransformPoint(Vector3 position) { throw new NotImplementedException(); }
        public Vector3 TransformPoint(Vector3 position) { throw new NotImplementedException(); }
        public void SetPositionAndRotation(Vector3 position, Quaternion rotation) { }
    }

    public class Rigidbody : Component
    {
        public bool isKinematic { get; set; }
        public Vector3 velocity { get; set; }
        public Vector3 angularVelocity { get; set; }
    }

    public class Renderer : Component
    {
        public void GetPropertyBlock(MaterialPropertyBlock properties) { }
        public void SetPropertyBlock(MaterialPropertyBlock properties) { }
    }

    public sealed class MaterialPropertyBlock
    {
        public void SetColor(string name, Color value) { }
        public void Clear() { }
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
        public static Quaternion Inverse(Quaternion rotation) { return new Quaternion(-rotation.x, -rotation.y, -rotation.z, rotation.w); }
        public static Quaternion operator *(Quaternion lhs, Quaternion rhs) { throw new NotImplementedException(); }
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
        public static void Log(object message) { }
        public static void LogWarning(object message) { }
        public static void LogError(object message) { }
    }

    public static class JsonUtility
    {
        public static string ToJson(object obj) { throw new NotImplementedException(); }
        public static T FromJson<T>(string json) { throw new NotImplementedException(); }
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
