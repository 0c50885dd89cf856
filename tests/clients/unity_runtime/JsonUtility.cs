// JsonUtility.FromJson as Unity's behaves for the scripts' answer classes: public fields by name, unknown keys
// ignored, nested classes created even when the JSON has null, ArgumentException on text that is not JSON.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.Reflection;
using System.Text;

namespace UnityEngine
{
    public static class JsonUtility
    {
        public static string ToJson(object obj) { throw new NotImplementedException("not used by the scripts"); }

        public static T FromJson<T>(string json)
        {
            var parser = new Parser(json ?? "");
            object value = parser.Document();
            var fields = value as Dictionary<string, object>;
            if (fields == null) throw new ArgumentException("JSON parse error: the top level is not an object");
            return (T)Fill(typeof(T), fields);
        }

        static object Fill(Type type, Dictionary<string, object> fields)
        {
            object target = Activator.CreateInstance(type, true);
            foreach (FieldInfo f in type.GetFields(BindingFlags.Public | BindingFlags.Instance))
            {
                object raw;
                if (!fields.TryGetValue(f.Name, out raw)) continue;
                f.SetValue(target, Convert(f.FieldType, raw));
            }
            return target;
        }

        static object Convert(Type type, object raw)
        {
            if (type == typeof(string)) return raw as string;
            if (type.IsArray)
            {
                var items = raw as List<object>;
                if (items == null) return Array.CreateInstance(type.GetElementType(), 0);
                Array array = Array.CreateInstance(type.GetElementType(), items.Count);
                for (int i = 0; i < items.Count; i++) array.SetValue(Convert(type.GetElementType(), items[i]), i);
                return array;
            }
            if (type == typeof(bool)) return raw is bool && (bool)raw;
            var number = raw as Number;
            double value = number != null ? (double)number : 0.0;
            if (type == typeof(int)) return (int)value;
            if (type == typeof(float)) return (float)value;
            if (type == typeof(double)) return value;
            if (type == typeof(long))
            {
                long n;
                bool exact = number != null && long.TryParse(number.text, NumberStyles.Integer, CultureInfo.InvariantCulture, out n);
                return exact ? long.Parse(number.text, CultureInfo.InvariantCulture) : (long)value;
            }
            if (type.IsClass) return Fill(type, raw as Dictionary<string, object> ?? new Dictionary<string, object>());
            return Activator.CreateInstance(type);
        }

        // A number as written (a long field needs the digits: a double cannot hold every long) and as a double.
        class Number
        {
            public string text;
            public static implicit operator double(Number n) { return double.Parse(n.text, CultureInfo.InvariantCulture); }
        }

        class Parser
        {
            readonly string s;
            int i;
            public Parser(string s) { this.s = s; }

            public object Document()
            {
                object v = Value();
                Space();
                if (i != s.Length) Fail("trailing text");
                return v;
            }

            void Fail(string what) { throw new ArgumentException("JSON parse error: " + what + " at " + i); }
            void Space() { while (i < s.Length && char.IsWhiteSpace(s[i])) i++; }

            object Value()
            {
                Space();
                if (i >= s.Length) Fail("unexpected end");
                char c = s[i];
                if (c == '{') return Obj();
                if (c == '[') return Arr();
                if (c == '"') return Str();
                if (Take("true")) return true;
                if (Take("false")) return false;
                if (Take("null")) return null;
                int start = i;
                while (i < s.Length && "+-0123456789.eE".IndexOf(s[i]) >= 0) i++;
                if (start == i) Fail("unexpected character");
                var n = new Number { text = s.Substring(start, i - start) };
                double unused;
                if (!double.TryParse(n.text, NumberStyles.Float, CultureInfo.InvariantCulture, out unused)) Fail("bad number");
                return n;
            }

            bool Take(string word)
            {
                if (string.CompareOrdinal(s, i, word, 0, word.Length) != 0) return false;
                i += word.Length;
                return true;
            }

            Dictionary<string, object> Obj()
            {
                var d = new Dictionary<string, object>();
                i++;
                Space();
                if (i < s.Length && s[i] == '}') { i++; return d; }
                while (true)
                {
                    Space();
                    if (i >= s.Length || s[i] != '"') Fail("expected a key");
                    string key = Str();
                    Space();
                    if (i >= s.Length || s[i] != ':') Fail("expected ':'");
                    i++;
                    d[key] = Value();
                    Space();
                    if (i < s.Length && s[i] == ',') { i++; continue; }
                    if (i < s.Length && s[i] == '}') { i++; return d; }
                    Fail("expected ',' or '}'");
                }
            }

            List<object> Arr()
            {
                var list = new List<object>();
                i++;
                Space();
                if (i < s.Length && s[i] == ']') { i++; return list; }
                while (true)
                {
                    list.Add(Value());
                    Space();
                    if (i < s.Length && s[i] == ',') { i++; continue; }
                    if (i < s.Length && s[i] == ']') { i++; return list; }
                    Fail("expected ',' or ']'");
                }
            }

            string Str()
            {
                var sb = new StringBuilder();
                i++;
                while (i < s.Length && s[i] != '"')
                {
                    char c = s[i++];
                    if (c != '\\') { sb.Append(c); continue; }
                    if (i >= s.Length) Fail("bad escape");
                    char e = s[i++];
                    switch (e)
                    {
                        case 'n': sb.Append('\n'); break;
                        case 't': sb.Append('\t'); break;
                        case 'r': sb.Append('\r'); break;
                        case 'b': sb.Append('\b'); break;
                        case 'f': sb.Append('\f'); break;
                        case 'u': sb.Append((char)int.Parse(s.Substring(i, 4), NumberStyles.HexNumber)); i += 4; break;
                        default: sb.Append(e); break;
                    }
                }
                if (i >= s.Length) Fail("unterminated string");
                i++;
                return sb.ToString();
            }
        }
    }
}
