"""A faster codec for the lcm-gen message classes, byte-identical to lcm-gen's.

lcm-gen's Python ``encode`` writes every field through a ``BytesIO`` (three writes per string),
and ``decode`` reads it back the same way; for a 16-joint message that is ~6 us each way, a large
share of a 1 ms tick. This module generates, from a class's own ``__slots__``,
``__typenames__`` and ``__dimensions__``, an encoder and a decoder that produce and accept exactly
the same bytes, with two shortcuts:

- consecutive scalars and each numeric array go through one ``struct`` call;
- string arrays (the joint names, which are the same in every message of a channel) are encoded
  once per distinct tuple of names and, when decoding, recognised by comparing the bytes with the
  last names seen, so the common case costs one comparison.

:func:`install` replaces ``encode``/``decode`` of a class with the generated ones and keeps
lcm-gen's as ``_lcmgen_encode``/``_lcmgen_decode``; tests compare both on random messages.
The generated classes in this folder stay exactly as lcm-gen writes them.
"""
from __future__ import annotations

import operator
import struct
from typing import Any

#: struct format character of each LCM primitive type.
_PRIMITIVE = {"int8_t": "b", "int16_t": "h", "int32_t": "i", "int64_t": "q", "byte": "B",
              "float": "f", "double": "d", "boolean": "b"}


def _names_chunk(names: tuple) -> bytes:
    """lcm-gen's encoding of a string array."""
    out = []
    for s in names:
        b = s.encode("utf-8")
        out.append(struct.pack(">I", len(b) + 1))
        out.append(b)
        out.append(b"\0")
    return b"".join(out)


class _StringArrayCache:
    """Encoded form of recently used string arrays, and the decoded form of the last one seen.

    The encoder's common case is the names of the last message encoded: a list comparison with
    a private copy of them (``sent_list``, equal element by element, which costs a pointer
    comparison per name when the strings are the same objects) instead of building and hashing
    a tuple."""

    __slots__ = ("encoded", "last_bytes", "last_list", "sent_list", "sent_chunk")

    def __init__(self):
        self.encoded: dict[tuple, bytes] = {}
        self.last_bytes = b""
        self.last_list: list[str] = []
        #: a copy of the names last encoded (never the caller's list, which it may change)
        self.sent_list: list[str] | None = None
        self.sent_chunk = b""

    def encode(self, names) -> bytes:
        key = tuple(names)
        chunk = self.encoded.get(key)
        if chunk is None:
            if len(self.encoded) > 64:  # a channel whose names change every message
                self.encoded.clear()
            chunk = self.encoded[key] = _names_chunk(key)
        return chunk

    def encode_first(self, names, count) -> bytes:
        """The encoding of ``names[:count]``, remembered as the last names sent."""
        key = tuple(names[:count])
        chunk = self.encode(key)
        self.sent_list, self.sent_chunk = list(key), chunk
        return chunk

    def decode(self, data: bytes, off: int, count: int) -> tuple[list[str], int]:
        last = self.last_bytes
        if count == len(self.last_list) and last and data.startswith(last, off):
            return list(self.last_list), off + len(last)
        start = off
        names = []
        unpack_from = struct.unpack_from
        for _ in range(count):
            (length,) = unpack_from(">I", data, off)
            off += 4
            if length < 1 or off + length > len(data):
                raise ValueError("Decode error")
            names.append(data[off:off + length - 1].decode("utf-8", "replace"))
            off += length
        self.last_bytes, self.last_list = bytes(data[start:off]), names
        return list(names), off


def _count(dim) -> str:
    """The generated code's expression for an array's length: its count field or a constant."""
    return f"m.{dim}" if isinstance(dim, str) and not dim.isdigit() else str(int(dim))


def _checked_counts(key) -> tuple:
    """``key`` (array counts) as ints; a count that is not an integer raises the ``TypeError``
    that lcm-gen's slice ``array[:count]`` raises."""
    return tuple(operator.index(c) for c in key)


def _build_encoder(cls, env: dict) -> list[str]:
    """Source of ``encode_one(msg) -> list[bytes]``.

    Consecutive numeric fields (scalars and numeric arrays, whatever their count fields) go
    through one precompiled ``struct.Struct`` per distinct tuple of counts, so a 16-joint state
    is three ``pack`` calls (head, names, the three arrays) instead of five. An array is
    sliced to its count as lcm-gen does only when it is longer or shorter than that (slicing a
    list of the right length would copy it for nothing), so a short array still fails as it
    does in lcm-gen."""
    slots, types, dims = cls.__slots__, cls.__typenames__, cls.__dimensions__
    enc = ["def encode_one(m):", "    parts = []"]
    run: list[tuple[str, str, str | None]] = []  # (format char, field, count expr or None)
    runs = [0]

    def flush():
        if not run:
            return
        i = runs[0]
        runs[0] += 1
        counts = [c for _, _, c in run if c is not None]
        if not counts:
            env[f"st_{i}"] = struct.Struct(">" + "".join(ch for ch, _, _ in run))
            enc.append(f"    parts.append(st_{i}.pack(" + ", ".join(f"m.{f}" for _, f, _ in run)
                       + "))")
        else:
            # the format of this run for a tuple of distinct counts, compiled once per tuple
            distinct = list(dict.fromkeys(counts))
            slot = {c: j for j, c in enumerate(distinct)}
            chars = [(ch, None if c is None else slot[c]) for ch, _, c in run]

            def make(key, chars=chars):
                key = _checked_counts(key)
                fmt = ">" + "".join(ch if j is None else f"{key[j]}{ch}" for ch, j in chars)
                return struct.Struct(fmt)
            env[f"make_{i}"] = make
            env[f"structs_{i}"] = {}
            for c in distinct:
                enc.append(f"    _c{slot[c]} = {c}")
            enc.append("    _k = (" + ", ".join(f"_c{j}" for j in range(len(distinct))) + ",)")
            enc.append(f"    _s = structs_{i}.get(_k)")
            enc.append("    if _s is None:")
            enc.append(f"        if len(structs_{i}) > 64: structs_{i}.clear()")
            enc.append(f"        _s = structs_{i}[_k] = make_{i}(_k)")
            pieces = []
            a = 0
            for ch, f, c in run:
                if c is None:
                    pieces.append(f"m.{f}")
                else:
                    n = f"_c{slot[c]}"
                    enc.append(f"    _a{a} = m.{f}")
                    enc.append(f"    if len(_a{a}) != {n}: _a{a} = _a{a}[:{n}]")
                    pieces.append(f"*_a{a}")
                    a += 1
            enc.append("    parts.append(_s.pack(" + ", ".join(pieces) + "))")
        run.clear()

    for i, (field, typ, dim) in enumerate(zip(slots, types, dims)):
        if dim is None and typ in _PRIMITIVE:
            run.append((_PRIMITIVE[typ], field, None))
            continue
        if dim is not None and len(dim) == 1 and typ in _PRIMITIVE and typ != "byte":
            run.append((_PRIMITIVE[typ], field, _count(dim[0])))
            continue
        flush()
        if dim is None:
            if typ == "string":
                enc.append(f"    _b = m.{field}.encode('utf-8')")
                enc.append("    parts.append(pack('>I', len(_b) + 1)); parts.append(_b); "
                           "parts.append(b'\\0')")
            else:  # a nested struct
                env[f"sub_{i}"] = _resolve(cls, typ)
                enc.append(f"    parts += sub_{i}._secact_encode_one(m.{field})")
            continue
        if len(dim) != 1:
            raise NotImplementedError(f"{cls.__name__}.{field}: multi-dimensional arrays")
        count = _count(dim[0])
        if typ == "byte":  # lcm-gen writes byte arrays as raw bytes (bytes: already they)
            enc.append(f"    _y = m.{field}[:{count}]")
            enc.append("    parts.append(_y if type(_y) is bytes else bytes(bytearray(_y)))")
        elif typ == "string":
            env[f"cache_{i}"] = _StringArrayCache()
            # the common case inline: the names of the last message (one list comparison)
            enc.append(f"    _x = m.{field}")
            enc.append(f"    if type(_x) is list and len(_x) == {count} and "
                       f"_x == cache_{i}.sent_list:")
            enc.append(f"        parts.append(cache_{i}.sent_chunk)")
            enc.append("    else:")
            enc.append(f"        parts.append(cache_{i}.encode_first(_x, {count}))")
        else:
            env[f"sub_{i}"] = _resolve(cls, typ)
            # indexed as lcm-gen does: fewer elements than counted raise IndexError
            enc.append(f"    _w = m.{field}")
            enc.append(f"    for _j in range({count}):")
            enc.append(f"        parts += sub_{i}._secact_encode_one(_w[_j])")
    flush()
    enc.append("    return parts")
    return enc


def _build_flat_encoder(cls, env: dict) -> list[str] | None:
    """Source of ``encode(m) -> bytes`` as one ``struct`` pack of the whole message, fingerprint
    included, for a type without nested types but arrays of them (``None`` for one with a
    nested scalar); a message whose nested arrays are not empty goes to ``encode_parts``.

    Every part of the message is a field of one format: scalars and numeric arrays as
    themselves, a string as its length, its bytes and a pad byte, a string array and a byte
    array as a run of bytes. The format depends on the array counts and on the lengths of
    those byte runs; it is compiled once per distinct tuple of them."""
    slots, types, dims = cls.__slots__, cls.__typenames__, cls.__dimensions__
    if any(t not in _PRIMITIVE and t != "string" and d is None for t, d in zip(types, dims)):
        return None
    body: list[str] = []
    fmt: list[tuple[str, int | None]] = [("8s", None)]  # (format, key index it is prefixed by)
    args = ["fp[0] if fp else fingerprint()"]
    key: list[str] = []   # the runtime ints the format depends on
    counts: dict[str, int] = {}  # count expression -> its key index

    def key_of(expr: str) -> int:
        if expr not in counts:
            counts[expr] = len(key)
            body.append(f"    _c{len(key)} = {expr}")
            key.append(f"_c{len(key)}")
        return counts[expr]

    for i, (field, typ, dim) in enumerate(zip(slots, types, dims)):
        if dim is None:
            if typ in _PRIMITIVE:
                fmt.append((_PRIMITIVE[typ], None))
                args.append(f"m.{field}")
            else:  # a string: length with its NUL, bytes, NUL
                j = len(key)
                body.append(f"    _b{i} = m.{field}.encode('utf-8')")
                body.append(f"    _c{j} = len(_b{i})")
                key.append(f"_c{j}")
                fmt += [("I", None), ("s", j), ("x", None)]
                args += [f"_c{j} + 1", f"_b{i}"]
            continue
        if len(dim) != 1:
            raise NotImplementedError(f"{cls.__name__}.{field}: multi-dimensional arrays")
        count = _count(dim[0])
        if typ == "byte":  # lcm-gen writes byte arrays as raw bytes (bytes: already they)
            body.append(f"    _y{i} = m.{field}[:{count}]")
            body.append(f"    if type(_y{i}) is not bytes: _y{i} = bytes(bytearray(_y{i}))")
            j = len(key)
            body.append(f"    _c{j} = len(_y{i})")
            key.append(f"_c{j}")
            fmt.append(("s", j))
            args.append(f"_y{i}")
        elif typ == "string":
            env[f"fcache_{i}"] = cache = _StringArrayCache()
            body.append(f"    _x = m.{field}")
            body.append(f"    if type(_x) is list and len(_x) == {count} and "
                        f"_x == fcache_{i}.sent_list:")
            body.append(f"        _y{i} = fcache_{i}.sent_chunk")
            body.append("    else:")
            body.append(f"        _y{i} = fcache_{i}.encode_first(_x, {count})")
            j = len(key)
            body.append(f"    _c{j} = len(_y{i})")
            key.append(f"_c{j}")
            fmt.append(("s", j))
            args.append(f"_y{i}")
        elif typ not in _PRIMITIVE:
            # an array of a nested type (external_force_t's wrenches): empty in the common
            # case, and then nothing of the message's bytes; otherwise the general encoder
            body.insert(0, f"    if {count} != 0: return encode_parts(m)")
            env["flat_needs_parts"] = True
        else:
            j = key_of(count)
            fmt.append((_PRIMITIVE[typ], j))
            body.append(f"    _a{i} = m.{field}")
            body.append(f"    if len(_a{i}) != _c{j}: _a{i} = _a{i}[:_c{j}]")
            args.append(f"*_a{i}")

    def make(k, fmt=tuple(fmt)):
        k = _checked_counts(k)
        return struct.Struct(">" + "".join(f if j is None else f"{k[j]}{f}" for f, j in fmt))
    env["make_flat"] = make
    env["structs_flat"] = {}
    return (["def encode(m):"] + body +
            ["    _k = (" + "".join(f"{k}, " for k in key) + ")",
             "    _s = structs_flat.get(_k)",
             "    if _s is None:",
             "        if len(structs_flat) > 64: structs_flat.clear()",
             "        _s = structs_flat[_k] = make_flat(_k)",
             "    return _s.pack(" + ", ".join(args) + ")"])


def _build(cls) -> tuple[Any, Any]:
    """Generate ``(encode_one(msg) -> list[bytes], decode_one(data, off) -> (msg, off))``."""
    slots, types, dims = cls.__slots__, cls.__typenames__, cls.__dimensions__
    env: dict[str, Any] = {"struct": struct, "cls": cls, "pack": struct.pack, "fp": [],
                           "unpack_from": struct.unpack_from}
    dec = ["def decode_one(data, off):", "    m = cls.__new__(cls)"]
    pending: list[tuple[str, str]] = []  # consecutive scalars: (format char, field)

    def flush():
        if not pending:
            return
        fmt = ">" + "".join(c for c, _ in pending)
        fields = [f for _, f in pending]
        size = struct.calcsize(fmt)
        lhs = ", ".join(f"m.{f}" for f in fields) + ("," if len(fields) == 1 else "")
        dec.append(f"    {lhs} = unpack_from({fmt!r}, data, off)")
        dec.append(f"    off += {size}")
        pending.clear()

    for i, (field, typ, dim) in enumerate(zip(slots, types, dims)):
        if dim is None:
            if typ in _PRIMITIVE:
                pending.append((_PRIMITIVE[typ], field))
                continue
            flush()
            if typ == "string":
                dec.append("    (_n,) = unpack_from('>I', data, off); off += 4")
                dec.append("    if _n < 1 or off + _n > len(data): raise ValueError('Decode error')")
                dec.append(f"    m.{field} = data[off:off + _n - 1].decode('utf-8', 'replace'); "
                           f"off += _n")
            else:  # a nested struct
                sub = _resolve(cls, typ)
                env[f"sub_{i}"] = sub
                dec.append(f"    m.{field}, off = sub_{i}._secact_decode_one(data, off)")
            continue
        flush()
        if len(dim) != 1:
            raise NotImplementedError(f"{cls.__name__}.{field}: multi-dimensional arrays")
        count = _count(dim[0])
        if typ == "byte":  # lcm-gen writes and reads byte arrays as raw bytes
            dec.append(f"    _c = {count}")
            dec.append(f"    if _c < 0 or off + _c > len(data): raise ValueError('Decode error')")
            dec.append(f"    m.{field} = bytes(data[off:off + _c])")
            dec.append("    off += _c")
        elif typ in _PRIMITIVE:
            c = _PRIMITIVE[typ]
            dec.append(f"    _c = {count}")
            dec.append(f"    m.{field} = unpack_from('>%d{c}' % _c, data, off)")
            dec.append(f"    off += _c * {struct.calcsize('>' + c)}")
            if typ == "boolean":
                dec.append(f"    m.{field} = [bool(x) for x in m.{field}]")
        elif typ == "string":
            env[f"cache_{i}"] = _StringArrayCache()
            dec.append(f"    m.{field}, off = cache_{i}.decode(data, off, {count})")
        else:
            sub = _resolve(cls, typ)
            env[f"sub_{i}"] = sub
            dec.append(f"    m.{field} = []")
            dec.append(f"    for _ in range({count}):")
            dec.append(f"        _x, off = sub_{i}._secact_decode_one(data, off)")
            dec.append(f"        m.{field}.append(_x)")
    flush()
    dec.append("    return m, off")
    enc = _build_encoder(cls, env)
    # encode(m): the same body with the fingerprint first and the parts joined (one frame
    # per message instead of three)
    general = (["def encode_parts(m):", "    parts = [fp[0] if fp else fingerprint()]"] +
               enc[2:-1] + ['    return b"".join(parts)'])
    flat = _build_flat_encoder(cls, env)
    if flat is None:
        top = ["def encode(m):"] + general[1:]
    else:  # with the general one where the flat one falls back on it (a nested array)
        top = flat + ([""] + general if env.get("flat_needs_parts") else [])
    exec(compile("\n".join(enc) + "\n\n" + "\n".join(top) + "\n\n" + "\n".join(dec) + "\n",
                 f"<codec {cls.__name__}>", "exec"), env)
    return env["encode_one"], env["decode_one"], env


def _resolve(cls, typename: str):
    """The class of a nested type name such as ``secact.msgs.wrench_t``."""
    from . import MESSAGE_TYPES
    if typename in MESSAGE_TYPES:
        return MESSAGE_TYPES[typename]
    short = typename.rsplit(".", 1)[-1]
    for full, sub in MESSAGE_TYPES.items():
        if full.rsplit(".", 1)[-1] == short:
            return sub
    raise NotImplementedError(f"{cls.__name__}: nested type {typename} is not a secact message")


def install(cls) -> None:
    """Give ``cls`` the generated codec (nested types must be installed first)."""
    if getattr(cls, "_secact_codec", False):
        return
    encode_one, decode_one, env = _build(cls)
    # The fingerprint of a type with nested types needs the package imported: computed on first
    # use, not at install time (which runs while secact.msgs is still importing).
    fp: list[bytes] = env["fp"]

    def fingerprint() -> bytes:
        if not fp:
            fp.append(cls._get_packed_fingerprint())
        return fp[0]
    env["fingerprint"] = fingerprint

    cls._lcmgen_encode = cls.encode
    cls._lcmgen_decode = staticmethod(cls.decode)

    encode = env["encode"]

    def decode(data):
        if hasattr(data, "read"):
            data = data.read()
        if data[:8] != (fp[0] if fp else fingerprint()):
            raise ValueError("Decode error")
        try:
            msg, end = decode_one(data, 8)
        except struct.error as exc:  # truncated: lcm-gen raises struct.error as well
            raise ValueError(f"Decode error: {exc}") from None
        return msg

    encode.__doc__ = f"Encode as lcm-gen does (fingerprint + payload); see {__name__}."
    encode.__qualname__ = f"{cls.__name__}.encode"
    decode.__doc__ = f"Decode what lcm-gen's encode writes; ValueError on anything else."
    cls._secact_encode_one = staticmethod(encode_one)
    cls._secact_decode_one = staticmethod(decode_one)
    cls.encode = encode
    cls.decode = staticmethod(decode)
    cls._secact_codec = True


__all__ = ["install"]
