"""ROS 2's own view of exograsp's ROS 2 output, for the checks in this folder and in
scripts/zenoh/: no exograsp code, only ROS 2's Python packages (rclpy, the message packages,
rosidl's type-description generator) and rmw_zenoh_cpp's rules as its sources state them.

- CDR: messages are (de)serialised by `rclpy.serialization` (Fast-CDR through
  rmw_fastrtps_cpp). `cdr_padding` computes, from the message's rosidl type and the XCDR1
  alignment rules, which bytes of a serialised message are alignment padding: the only bytes
  two correct serialisations may differ in (Fast-CDR leaves them uninitialised).
- Type hashes: `type_hashes` runs `rosidl_generator_type_description` on the `.msg` files.
- Liveliness tokens: `parse_token` / `decode_qos` follow rmw_zenoh_cpp's
  `liveliness_utils.cpp` (`Entity::make`, `keyexpr_to_qos`) and its `qos.cpp` defaults;
  `rebuild_token` is its `Entity` constructor (`qos_to_keyexpr`), and `gid` its GID
  (`simplified_XXH3_128bits` of that string, low 64 bits then high 64, little endian).
"""

import array
import contextlib
import io
import json
import sys
import tempfile
from pathlib import Path

# --- CDR ------------------------------------------------------------------------------------

PRIMITIVE_SIZES = {
    "boolean": 1, "octet": 1, "char": 1, "uint8": 1, "int8": 1,
    "uint16": 2, "int16": 2, "wchar": 2,
    "uint32": 4, "int32": 4, "float": 4,
    "uint64": 8, "int64": 8, "double": 8,
}


class Layout:
    """Walks a message as XCDR1 lays it out (offsets after the 4-byte encapsulation header):
    every primitive aligned to its size, strings and sequences a uint32 length first."""

    def __init__(self):
        self.pos = 0
        self.padding = []

    def align(self, n):
        pad = (-self.pos) % n
        self.padding.extend(range(self.pos, self.pos + pad))
        self.pos += pad

    def primitive(self, typename, count=1):
        size = PRIMITIVE_SIZES[typename]
        if count:
            self.align(size)
        self.pos += size * count

    def string(self, value):
        self.primitive("uint32")
        self.pos += len(value.encode("utf-8")) + 1

    def value(self, t, v):
        from rosidl_parser import definition as d
        if isinstance(t, d.BasicType):
            self.primitive(t.typename)
        elif isinstance(t, (d.UnboundedString, d.BoundedString)):
            self.string(v)
        elif isinstance(t, d.NamespacedType):
            self.message(v)
        elif isinstance(t, d.AbstractNestedType):
            if isinstance(t, d.AbstractSequence):
                self.primitive("uint32")
            self.elements(t.value_type, v)
        else:
            raise TypeError(f"no CDR layout for {t}")

    def elements(self, t, values):
        from rosidl_parser import definition as d
        if isinstance(t, d.BasicType):
            # A run of primitives: aligned once, then contiguous.
            self.primitive(t.typename, len(values))
        else:
            for v in values:
                self.value(t, v)

    def message(self, msg):
        for name, t in zip(msg.__slots__, msg.SLOT_TYPES):
            self.value(t, getattr(msg, name))


def cdr_padding(msg):
    """Offsets (in the serialised message, header included) of its alignment padding, and the
    length the body must have."""
    lay = Layout()
    lay.message(msg)
    return [4 + p for p in lay.padding], 4 + lay.pos


def compare_outside_padding(ours, reference, msg):
    """Differences between exograsp's serialisation of `msg` (`ours`) and rclpy's
    (`reference`) outside the alignment padding, and what the padding holds in `ours`; []
    when they are the same message byte for byte. `ours` must be exactly the layout's length.
    rclpy's buffer may run past the message's end: rmw_fastrtps_cpp's rmw_serialize sizes it
    by the type support's size estimate, which counts an alignment before every sequence of
    8-byte values, even an empty one (rmw_zenoh_cpp publishes get_serialized_data_length()
    bytes, the message alone); those bytes are not compared, and `tail` counts them."""
    padding, length = cdr_padding(msg)
    problems = []
    if len(ours) != length:
        problems.append(f"{len(ours)} bytes, the CDR layout of the message has {length}")
    if len(reference) < length:
        problems.append(f"rclpy wrote {len(reference)} bytes, the CDR layout has {length}")
    pad = set(padding)
    n = min(len(ours), len(reference), length)
    diff = [i for i in range(n) if i not in pad and ours[i] != reference[i]]
    if diff:
        i = diff[0]
        problems.append(f"{len(diff)} bytes differ outside the padding, the first at {i}: "
                        f"{ours[i:i + 8].hex()} vs rclpy {reference[i:i + 8].hex()}")
    nonzero = [i for i in padding if i < len(ours) and ours[i] != 0]
    if nonzero:
        problems.append(f"padding bytes not zero at {nonzero[:8]}")
    return problems, max(0, len(reference) - length)


def fields_differ(a, b, path=""):
    """Field-by-field differences between two messages (or values), named by their path."""
    if hasattr(a, "__slots__") and hasattr(a, "SLOT_TYPES"):
        out = []
        for name in a.__slots__:
            out += fields_differ(getattr(a, name), getattr(b, name), f"{path}.{name.lstrip('_')}")
        return out
    if hasattr(a, "item") and getattr(a, "ndim", 1) == 0:  # a numpy scalar
        a, b = a.item(), b.item() if hasattr(b, "item") else b
    if isinstance(a, (list, tuple, bytes, bytearray, array.array)) or getattr(a, "ndim", 0) > 0:
        a_list, b_list = list(a), list(b)
        if len(a_list) != len(b_list):
            return [f"{path}: {len(a_list)} elements vs {len(b_list)}"]
        out = []
        for i, (x, y) in enumerate(zip(a_list, b_list)):
            out += fields_differ(x, y, f"{path}[{i}]")
            if len(out) > 4:
                break
        return out
    if isinstance(a, float) and isinstance(b, float):
        same = a == b or (a != a and b != b)
        return [] if same else [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def message_class(type_name):
    """`sensor_msgs/msg/Image` → the rclpy message class."""
    import importlib
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def fill(msg, fields):
    """Sets a message's fields from a JSON object; `{"hex": "…"}` is a byte sequence."""
    for k, v in fields.items():
        cur = getattr(msg, k)
        if isinstance(v, dict) and "hex" in v and len(v) == 1:
            setattr(msg, k, bytes.fromhex(v["hex"]))
        elif isinstance(v, dict):
            fill(cur, v)
        else:
            setattr(msg, k, v)
    return msg


# --- type hashes ----------------------------------------------------------------------------

def share_dir(package):
    """share/<package> of the ROS 2 wheels (installed under the Python's prefix)."""
    d = Path(sys.prefix) / "share" / package
    if not d.is_dir():
        raise FileNotFoundError(f"{d}: the ROS 2 package {package} is not installed in this Python")
    return d


def type_hashes(types, msg_dirs=None):
    """RIHS01 hashes of `types` (`pkg/msg/Name`) and of every type they reference, computed by
    rosidl_generator_type_description from the `.msg` files (converted to IDL by
    rosidl_adapter). `msg_dirs` maps a package to its `msg/` folder (default: the installed
    package's share/<pkg>/msg)."""
    from rosidl_adapter.msg import convert_msg_to_idl
    from rosidl_generator_type_description import generate_type_hash

    needed = {"builtin_interfaces": ["Time"], "std_msgs": ["Header"],
              "sensor_msgs": ["RegionOfInterest"]}
    for t in types:
        pkg, _, name = t.split("/")
        needed.setdefault(pkg, [])
        if name not in needed[pkg]:
            needed[pkg].append(name)
    order = ["builtin_interfaces", "std_msgs"] + [p for p in needed
                                                   if p not in ("builtin_interfaces", "std_msgs")]
    hashes = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        includes = []
        for pkg in order:
            src = Path((msg_dirs or {}).get(pkg) or share_dir(pkg) / "msg").resolve()
            idl_root = tmp / "idl" / pkg
            out = tmp / "json" / pkg
            tuples = []
            for name in needed[pkg]:
                msg_file = src / f"{name}.msg"
                if not msg_file.is_file():
                    raise FileNotFoundError(f"{msg_file}: no such message definition")
                (idl_root / "msg").mkdir(parents=True, exist_ok=True)
                with contextlib.redirect_stdout(io.StringIO()):  # it prints each file it reads
                    convert_msg_to_idl(src.parent.resolve(), pkg, Path("msg") / f"{name}.msg",
                                       idl_root / "msg")
                tuples.append(f"{idl_root}:msg/{name}.idl")
            args = tmp / f"{pkg}_args.json"
            args.write_text(json.dumps({
                "package_name": pkg, "output_dir": str(out), "idl_tuples": tuples,
                "include_paths": includes}))
            for f in generate_type_hash(str(args)):
                content = json.loads(Path(f).read_text())
                for h in content["type_hashes"]:
                    hashes[h["type_name"]] = h["hash_string"]
            includes = includes + [f"{pkg}:{out}"]
    return hashes


def dds_name(type_name):
    """`sensor_msgs/msg/Image` → `sensor_msgs::msg::dds_::Image_` (rmw's DDS type name)."""
    pkg, kind, name = type_name.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


# --- rmw_zenoh_cpp's liveliness tokens --------------------------------------------------------

# liveliness_utils.cpp, enum KeyexprIndex.
TOKEN_FIELDS = ["admin_space", "domain", "zid", "nid", "id", "entity", "enclave", "namespace",
                "node", "topic", "type", "type_hash", "qos"]
ENTITIES = {"NN", "MP", "MS", "SS", "SC"}


def rmw_zenoh_default_qos():
    """rmw_zenoh_cpp's QoS::default_qos() (qos.cpp; Jazzy ≥ 0.2.3, Kilted, Rolling ≥ 0.5.0):
    keep last 42, reliable, volatile, infinite deadline / lifespan / lease, automatic."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy,
                           ReliabilityPolicy)
    infinite = (9223372036, 854775807)  # RMW_DURATION_INFINITE (rmw/time.h)
    return {
        "history": int(HistoryPolicy.KEEP_LAST), "depth": 42,
        "reliability": int(ReliabilityPolicy.RELIABLE),
        "durability": int(DurabilityPolicy.VOLATILE),
        "deadline": infinite, "lifespan": infinite,
        "liveliness": int(LivelinessPolicy.AUTOMATIC), "lease": infinite,
    }


class TokenError(ValueError):
    pass


def _number(text, default, what):
    # str_to_size_t: empty → the default; otherwise digits only.
    if text == "":
        return default
    if not text.isdigit():
        raise TokenError(f"QoS {what}: `{text}` is not a number")
    return int(text)


def decode_qos(field, defaults=None):
    """keyexpr_to_qos: `<rel>:<dur>:<hist>,<depth>:<deadline s>,<ns>:<lifespan s>,<ns>:<liv>,<s>,<ns>`,
    every empty field taken from `defaults` (rmw_zenoh's default_qos())."""
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy,
                           ReliabilityPolicy)
    dq = defaults or rmw_zenoh_default_qos()
    parts = field.split(":")
    if len(parts) < 6:
        raise TokenError(f"QoS `{field}`: {len(parts)} `:`-groups, rmw_zenoh needs 6")
    hist, deadline, lifespan, live = (p.split(",") for p in parts[2:6])
    if len(hist) < 2 or len(deadline) < 2 or len(lifespan) < 2 or len(live) < 3:
        raise TokenError(f"QoS `{field}`: a group has too few `,`-parts")

    def enum(text, policy, default, what):
        # The str_to_qos_* maps: the policies' numbers (BEST_AVAILABLE only from Jazzy 0.2.10).
        if text == "":
            return default
        allowed = {str(int(v)) for v in policy}
        if text not in allowed:
            raise TokenError(f"QoS {what}: `{text}` is not one of {sorted(allowed)}")
        return int(text)

    return {
        "reliability": enum(parts[0], ReliabilityPolicy, dq["reliability"], "reliability"),
        "durability": enum(parts[1], DurabilityPolicy, dq["durability"], "durability"),
        "history": enum(hist[0], HistoryPolicy, dq["history"], "history"),
        "depth": _number(hist[1], dq["depth"], "depth"),
        "deadline": (_number(deadline[0], dq["deadline"][0], "deadline s"),
                     _number(deadline[1], dq["deadline"][1], "deadline ns")),
        "lifespan": (_number(lifespan[0], dq["lifespan"][0], "lifespan s"),
                     _number(lifespan[1], dq["lifespan"][1], "lifespan ns")),
        "liveliness": enum(live[0], LivelinessPolicy, dq["liveliness"], "liveliness"),
        "lease": (_number(live[1], dq["lease"][0], "lease s"),
                  _number(live[2], dq["lease"][1], "lease ns")),
    }


def encode_qos(q, defaults=None):
    """qos_to_keyexpr: every field equal to default_qos() left empty."""
    dq = defaults or rmw_zenoh_default_qos()

    def f(key, idx=None):
        v, d = (q[key], dq[key]) if idx is None else (q[key][idx], dq[key][idx])
        return "" if v == d else str(v)
    return (f"{f('reliability')}:{f('durability')}:{f('history')},{f('depth')}:"
            f"{f('deadline', 0)},{f('deadline', 1)}:{f('lifespan', 0)},{f('lifespan', 1)}:"
            f"{f('liveliness')},{f('lease', 0)},{f('lease', 1)}")


def demangle(s):
    return s.replace("%", "/")


def parse_token(key):
    """Entity::make(keyexpr): the fields of a liveliness token, names demangled, the QoS
    decoded; a TokenError says what rmw_zenoh would reject."""
    parts = key.split("/")
    if len(parts) < TOKEN_FIELDS.index("node") + 1:
        raise TokenError(f"{key}: {len(parts)} parts, at least 9 expected")
    if any(p == "" for p in parts):
        raise TokenError(f"{key}: an empty part")
    if parts[0] != "@ros2_lv":
        raise TokenError(f"{key}: admin space `{parts[0]}`, expected @ros2_lv")
    if parts[5] not in ENTITIES:
        raise TokenError(f"{key}: entity `{parts[5]}` is not one of {sorted(ENTITIES)}")
    if not parts[1].isdigit():
        raise TokenError(f"{key}: domain `{parts[1]}` is not a number")
    tok = dict(zip(TOKEN_FIELDS, parts))
    for k in ("enclave", "namespace", "node", "topic", "type", "type_hash"):
        if k in tok:
            tok[k] = demangle(tok[k])
    if tok["entity"] != "NN":
        if len(parts) < len(TOKEN_FIELDS):
            raise TokenError(f"{key}: a {tok['entity']} token has {len(TOKEN_FIELDS)} parts")
        tok["qos_decoded"] = decode_qos(tok["qos"])
    return tok


def mangle(s):
    return s.replace("/", "%")


def rebuild_token(tok):
    """The Entity constructor: the key rmw_zenoh rebuilds from a parsed token (QoS written
    back by qos_to_keyexpr) — the string its graph hashes into the entity's GID."""
    parts = ["@ros2_lv", tok["domain"], tok["zid"], tok["nid"], tok["id"], tok["entity"],
             mangle(tok["enclave"]), mangle(tok["namespace"]), mangle(tok["node"])]
    if tok["entity"] != "NN":
        parts += [mangle(tok["topic"]), mangle(tok["type"]), mangle(tok["type_hash"]),
                  encode_qos(tok["qos_decoded"])]
    return "/".join(parts)


def gid(rebuilt_token):
    """simplified_XXH3_128bits(token): XXH3-128 (seed 0), low 64 bits then high 64, each little
    endian — as rmw_zenoh memcpy's them into the 16-byte GID."""
    import xxhash
    return xxhash.xxh3_128_intdigest(rebuilt_token.encode()).to_bytes(16, "little")


def qos_profile(q):
    """The decoded QoS as an rclpy QoSProfile (what `ros2 topic info -v` prints)."""
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)

    def dur(sn):
        return Duration(seconds=sn[0], nanoseconds=sn[1])
    return QoSProfile(
        history=HistoryPolicy(q["history"]), depth=q["depth"],
        reliability=ReliabilityPolicy(q["reliability"]),
        durability=DurabilityPolicy(q["durability"]),
        deadline=dur(q["deadline"]), lifespan=dur(q["lifespan"]),
        liveliness=LivelinessPolicy(q["liveliness"]),
        liveliness_lease_duration=dur(q["lease"]))

