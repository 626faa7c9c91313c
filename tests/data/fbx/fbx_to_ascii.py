#!/usr/bin/env python3
"""Rewrites a binary FBX 7.x file as ASCII FBX with the same node tree, so an ASCII file holds exactly
the content of a binary one (Blender 3.4 writes binary FBX only; assimp's ASCII exporter re-derives
the scene through its own importer and loses the baked takes, so it is not used).

    python3 tests/data/fbx/fbx_to_ascii.py IN.fbx OUT.fbx

Only what Blender's exporter writes is handled: every property type of FBX 7.x binary records
(Y C I F D L S R and the f d l i b arrays, zlib-compressed or not); S names "Name\\x00\\x01Class"
become "Class::Name" as ASCII FBX writes them; the binary-only FileId record is left out.
"""
import base64
import struct
import sys
import zlib

MAGIC = b"Kaydara FBX Binary  \x00"


def read_nodes(data, version):
    wide = version >= 7500
    head = struct.Struct("<QQQ" if wide else "<III")
    null_len = head.size + 1

    def node(at):
        end, count, _plen = head.unpack_from(data, at)
        at += head.size
        name_len = data[at]
        at += 1
        name = data[at:at + name_len].decode("ascii")
        at += name_len
        if end == 0:
            return None, at
        props = []
        for _ in range(count):
            t = chr(data[at])
            at += 1
            if t == "Y":
                props.append(("i", struct.unpack_from("<h", data, at)[0])); at += 2
            elif t == "C":
                props.append(("c", data[at] != 0)); at += 1
            elif t == "I":
                props.append(("i", struct.unpack_from("<i", data, at)[0])); at += 4
            elif t == "F":
                props.append(("f", struct.unpack_from("<f", data, at)[0])); at += 4
            elif t == "D":
                props.append(("f", struct.unpack_from("<d", data, at)[0])); at += 8
            elif t == "L":
                props.append(("i", struct.unpack_from("<q", data, at)[0])); at += 8
            elif t in "fdlib":
                n, enc, clen = struct.unpack_from("<III", data, at)
                at += 12
                raw = data[at:at + clen]
                at += clen
                if enc == 1:
                    raw = zlib.decompress(raw)
                fmt = {"f": "f", "d": "d", "l": "q", "i": "i", "b": "B"}[t]
                values = struct.unpack("<%d%s" % (n, fmt), raw)
                props.append(("a" + ("f" if t in "fd" else "i"), values))
            elif t == "S":
                n = struct.unpack_from("<I", data, at)[0]
                at += 4
                props.append(("s", data[at:at + n])); at += n
            elif t == "R":
                n = struct.unpack_from("<I", data, at)[0]
                at += 4
                props.append(("r", data[at:at + n])); at += n
            else:
                raise ValueError("unknown property type %r at byte %d" % (t, at - 1))
        children = []
        scoped = at < end  # a nested list, even an empty one, is written as { }: assimp needs the scope
        while at < end:
            child, at = node(at)
            if child is None:  # the NULL record that closes a nested list
                break
            children.append(child)
        return (name, props, children, scoped), end

    nodes = []
    at = 27
    while at + null_len <= len(data):
        n, at = node(at)
        if n is None:
            break
        nodes.append(n)
    return nodes


def text_string(raw):
    if b"\x00\x01" in raw:
        name, cls = raw.split(b"\x00\x01", 1)
        raw = cls + b"::" + name
    return '"' + raw.decode("utf-8", "replace").replace('"', "&quot;") + '"'


def number(v):
    if isinstance(v, float):
        r = repr(v)
        return r if r not in ("inf", "-inf", "nan") else "0"
    return str(v)


def write_nodes(out, nodes, depth):
    tab = "\t" * depth
    for name, props, children, scoped in nodes:
        if depth == 0 and name == "FileId":
            continue
        arrays = [p for p in props if p[0] in ("af", "ai")]
        if arrays:
            values = arrays[0][1]
            out.append("%s%s: *%d {\n%s\ta: %s\n%s}\n" % (tab, name, len(values), tab, ",".join(number(v) for v in values), tab))
            continue
        texts = []
        for kind, v in props:
            if kind == "s":
                texts.append(text_string(v))
            elif kind == "r":
                texts.append('"' + base64.b64encode(v).decode("ascii") + '"')
            elif kind == "c":
                texts.append("T" if v else "F")
            else:
                texts.append(number(v))
        line = "%s%s: %s" % (tab, name, ", ".join(texts))
        if scoped or children or not props:
            out.append(line + " {\n")
            write_nodes(out, children, depth + 1)
            out.append(tab + "}\n")
        else:
            out.append(line + "\n")


def main():
    src, dst = sys.argv[1], sys.argv[2]
    data = open(src, "rb").read()
    if not data.startswith(MAGIC):
        sys.exit(src + ": not a binary FBX file")
    version = struct.unpack_from("<I", data, 23)[0]
    nodes = read_nodes(data, version)
    out = ["; FBX %d.%d.0 project file\n; converted from %s by fbx_to_ascii.py\n; ----------------------------------------------------\n\n"
           % (version // 1000, version % 1000 // 100, src.split("/")[-1])]
    write_nodes(out, nodes, 0)
    with open(dst, "w") as f:
        f.write("".join(out))


main()
