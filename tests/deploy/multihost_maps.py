#!/usr/bin/env python3
"""Map and tile comparisons of the multi-host tests (multihost_lib.sh sources the callers).

  compare [--base FILE] [--shard I/N] [--subset] RUN REF...
      RUN's /map.png (+ RUN.yaml) against references, each one sensor alone, by the
      rule that multihost_test.sh's header derives: the cells observed are those some
      reference observed; a cell one reference alone observed has that reference's
      palette index or one step beside it; a cell several observed is observed (any
      index: within the clamp range). --shard keeps only the cells of shard I of N's
      chunks (fusion/ShardPartition.h); --subset asserts only that RUN observed no
      cell outside the references (what a restart can still promise), the rest is
      counted. BASE: another run, for the count of shared cells whose index differs.
      Prints one line of counts; exits 1 on a cell outside the rule.
  fetch-tiles PORT DIR
      Every tile /tiles/z/x/y.png of the pyramid /api/status names, z = 0..max_zoom,
      from 127.0.0.1:PORT (run it on the gateway's host), into DIR/z-x-y.png, and the
      pyramid into DIR/pyramid.json.
  compare-tiles DIR_A DIR_B
      Two gateways' tiles: the same pyramid and tiles; counts the byte-identical ones;
      in the others every pixel unknown in both or known in both and at most one
      palette step apart. Exits 1 otherwise.
"""
import json
import os
import re
import struct
import sys
import urllib.request
import zlib

UNKNOWN = 250  # palette index of a never observed cell (docs/tiles.md)


def decode_palette_png(data, what):
    """(width, rows): the palette indices of an 8-bit palette PNG, row 0 first."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n", what + ": not a PNG"
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, colour = struct.unpack(">IIBB", body[:10])
            assert depth == 8 and colour == 3, what + ": not an 8-bit palette PNG"
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw, rows, prev = zlib.decompress(idat), [], bytearray(w)
    for y in range(h):
        f, line = raw[y * (w + 1)], bytearray(raw[y * (w + 1) + 1:(y + 1) * (w + 1)])
        for x in range(w):
            a, b = (line[x - 1] if x else 0), prev[x]
            c = prev[x - 1] if x else 0
            if f == 1: line[x] = (line[x] + a) & 255
            elif f == 2: line[x] = (line[x] + b) & 255
            elif f == 3: line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, rows


def load_map(path):
    """{(ix, iy): palette index} of the observed cells of a /map.png + its map.yaml."""
    w, rows = decode_palette_png(open(path, "rb").read(), path)
    h = len(rows)
    yaml = open(path + ".yaml").read()
    res = float(re.search(r"resolution: *([-0-9.e+]+)", yaml).group(1))
    ox, oy = (float(v) for v in re.search(r"origin: *\[([^,]+), *([^,]+),", yaml).groups())
    x0, y0 = round(ox / res), round(oy / res)
    return {(x0 + x, y0 + (h - 1 - y)): rows[y][x]
            for y in range(h) for x in range(w) if rows[y][x] != UNKNOWN}


M64 = (1 << 64) - 1


def shard_of_chunk(cx, cy, count):
    """docs/fusion.md, "Sharded fusion": super-tiles of 8 x 8 chunks, SplitMix64's finaliser."""
    sx, sy = cx // 8, cy // 8  # floor division, as the partition's
    z = ((sx & 0xffffffff) << 32) | (sy & 0xffffffff)
    z = (z + 0x9E3779B97F4A7C15) & M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return (z ^ (z >> 31)) % count


def compare(args):
    base, base_name, shard, subset = None, "", None, False
    while args and args[0].startswith("--"):
        if args[0] == "--base": base, base_name, args = load_map(args[1]), os.path.basename(args[1]), args[2:]
        elif args[0] == "--shard": shard, args = tuple(int(v) for v in args[1].split("/")), args[2:]
        elif args[0] == "--subset": subset, args = True, args[1:]
        else: sys.exit("compare: unknown option " + args[0])
    run, names = load_map(args[0]), [os.path.basename(p).rsplit(".", 1)[0] for p in args[1:]]
    refs = [load_map(p) for p in args[1:]]
    keep = (lambda c: True) if shard is None else (
        lambda c: shard_of_chunk(c[0] // 64, c[1] // 64, shard[1]) == shard[0])  # 64 x 64 cells a chunk
    bad, alone, shared, moved, step, missing, off = [], [0] * len(refs), 0, 0, 0, 0, 0
    cells = set(run).union(*refs)
    for cell in filter(keep, cells):
        seen = [i for i, r in enumerate(refs) if cell in r]
        ir = run.get(cell)
        if ir is None:
            missing += 1
            if not subset: bad.append((cell, "observed by %s, unknown here" % names[seen[0]]))
        elif not seen:
            bad.append((cell, "observed here, by no reference"))
        elif len(seen) > 1:
            shared += 1  # within the bound: any index of an observed cell
            if base is not None and base.get(cell) != ir: moved += 1
        else:
            i = seen[0]
            alone[i] += 1
            d = abs(ir - refs[i][cell])
            step += d == 1
            off += d > 1
            if d > 1 and not subset:
                bad.append((cell, "%s alone saw it: index %d, reference %d" % (names[i], ir, refs[i][cell])))
    print("cells%s: alone %s (%d of them one step off, float rounding; %d more than one step), "
          "%d by several (bound 2c)%s; %d of the references' unknown here; %d outside"
          % ("" if shard is None else " of shard %d/%d's chunks" % shard,
             ", ".join("%s %d" % (n, k) for n, k in zip(names, alone)), step, off, shared,
             "" if base is None else ", %d of them not as in %s" % (moved, base_name),
             missing, len(bad)))
    for cell, why in sorted(bad)[:10]: print("  cell %s: %s" % (cell, why))
    return 1 if bad or (not subset and 0 in alone) else 0


def fetch_tiles(port, out):
    get = lambda path: urllib.request.urlopen("http://127.0.0.1:%s%s" % (port, path), timeout=10).read()
    pyramid = json.loads(get("/api/status"))["pyramid"]
    os.makedirs(out, exist_ok=True)
    json.dump(pyramid, open(os.path.join(out, "pyramid.json"), "w"), sort_keys=True)
    n = 0
    for z in range(pyramid["max_zoom"] + 1):
        for x in range(2 ** z):
            for y in range(2 ** z):
                open(os.path.join(out, "%d-%d-%d.png" % (z, x, y)), "wb").write(get("/tiles/%d/%d/%d.png" % (z, x, y)))
                n += 1
    print("%d tiles, max zoom %d" % (n, pyramid["max_zoom"]))
    return 0


def compare_tiles(a, b):
    pa, pb = (open(os.path.join(d, "pyramid.json")).read() for d in (a, b))
    if pa != pb:
        print("the pyramids differ: %s against %s" % (pa, pb))
        return 1
    names = sorted(f for f in os.listdir(a) if f.endswith(".png"))
    if names != sorted(f for f in os.listdir(b) if f.endswith(".png")):
        print("different tile sets")
        return 1
    same, step, bad = 0, 0, []
    for f in names:
        da, db = (open(os.path.join(d, f), "rb").read() for d in (a, b))
        if da == db:
            same += 1
            continue
        (wa, ra), (wb, rb) = decode_palette_png(da, f), decode_palette_png(db, f)
        if (wa, len(ra)) != (wb, len(rb)):
            bad.append((f, "sizes differ"))
            continue
        for y, (la, lb) in enumerate(zip(ra, rb)):
            for x, (ia, ib) in enumerate(zip(la, lb)):
                if ia == ib: continue
                if UNKNOWN in (ia, ib) or abs(ia - ib) > 1: bad.append((f, "pixel (%d, %d): %d against %d" % (x, y, ia, ib)))
                else: step += 1
    print("%d tiles: %d byte for byte identical, %d differ; %d pixels one palette step apart; %d pixels outside"
          % (len(names), same, len(names) - same, step, len(bad)))
    for f, why in bad[:10]: print("  %s: %s" % (f, why))
    return 1 if bad else 0


if __name__ == "__main__":
    cmd, rest = sys.argv[1], sys.argv[2:]
    if cmd == "compare":
        sys.exit(compare(rest))
    if cmd == "fetch-tiles": sys.exit(fetch_tiles(*rest))
    if cmd == "compare-tiles": sys.exit(compare_tiles(*rest))
    sys.exit("multihost_maps.py: unknown command " + cmd)
