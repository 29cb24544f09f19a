#!/usr/bin/python3
"""Where a render's time goes, from a sampling profile: `perf record` of `wvol render`
(built with -g, so that inlined code keeps its functions in the line tables), each sample's
address resolved to its chain of inlined functions by addr2line, and the chain's innermost
function named in PHASES deciding the sample's phase.

Usage:
  /usr/bin/python3 bench/render_profile.py WVOL_BINARY INPUT [--tf bone] [--view front|oblique]
      [--size 512x1024] [--frames 20] [-T 1] [--json]

Phases, as shares of the frames' samples (the open's, before the first frame, are counted
apart): decode (the codec's cell decode, or a raw volume's cells read and converted),
bricks (assembling a block's brick from its neighbours' cells, and the per-cell corner
quads of central differences), sampling (positions, the trilinear blend of value and
gradient, the transfer-function lookup), shading, compositing, traversal (tiles, the
octree's front-to-back lists, footprints, the rays' spans in a block, skipping hidden
cells, the opaque quadtree, lane refills), and other (opening the file, the image, the
kernel). Shares are of all samples; frames dominate with --frames 20.
Needs perf (linux-perf) and binutils' addr2line.
"""
import argparse
import collections
import json
import os
import subprocess
import sys
import tempfile

# Work done once, before the frames (reading and expanding the file, the cell ranges, the
# octree's ranges): a sample whose chain holds any of these is "open", whatever else.
OPEN = ["model_decode_chunk", "code_uint", "expand_record", "compute_cell_ranges", "for_each_decoded_block",
        "serialize_record", "predict_average", "join_ranges", "make_source", "read_volume", "CompressedVolume::open",
        "MinMaxOctree::build", "InputFile", "inflate", "read_nrrd", "parallel_for", "block_range"]

# Innermost first: the first function of a sample's inline chain that matches decides.
PHASES = [
    ("decode", ["decode_cell", "decode_lossy", "decode_block", "cells_float", "CompressedVolume::cell",
                "CompressedSource", "RawSource",
                "copy_cell", "convert_cell", "block_voxels", "with_block", "expand_chunk", "join_coarser"]),
    ("shading", ["shade", "inv_sqrt", "specular_at"]),
    ("compositing", ["composite(", "write_tile"]),
    ("sampling", ["blend_lane", "blend_corners", "planes(", "transpose", "classify", "at_linear4", "pair(",
                  "sample_round", "Frame::at", "trilinear", "gradient_c", "lerp"]),
    ("bricks", ["make_brick", "fill_cell_corners", "assemble", "cells_that_show", "decode_neighbours",
                "ApronMap", "NeededCells", "join_corner_gradients", "make_coarse_brick"]),
    ("traversal", ["march_avx2", "march(", "mask_bit", "positions(", "live_rays", "footprint", "span", "render_block",
                   "render_tile", "list_blocks", "sort_front_to_back", "visible_cells", "begin_tile",
                   "Frame::ray", "OpaqueQuadtree", "MinMaxOctree", "project_box", "block_box", "take_tiles",
                   "FifoCache", "march_coarse", "coarse_sample"]),
]


def phase_of(chain):
    if any(k in fn for fn in chain for k in OPEN):
        return "open"
    for fn in chain:
        for name, keys in PHASES:
            if any(k in fn for k in keys):
                return name
    return "other"


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("wvol")
    p.add_argument("input")
    p.add_argument("--tf", default="bone")
    p.add_argument("--view", default="front", choices=["front", "oblique"])
    p.add_argument("--size", default="512x1024")
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("-T", "--threads", type=int, default=1)
    p.add_argument("--json", action="store_true")
    p.add_argument("--unclassified", type=int, default=0, metavar="N",
                   help="also list the N functions whose samples fell to 'other'")
    a = p.parse_args()
    view = ["--view", "front"] if a.view == "front" else ["--azimuth", "35", "--elevation", "25"]
    with tempfile.TemporaryDirectory() as tmp:
        data = os.path.join(tmp, "perf.data")
        cmd = [a.wvol, "render", a.input, "-o", os.path.join(tmp, "x.png"), "-f", "--tf", a.tf, "--size", a.size,
               "--frames", str(a.frames), "-T", str(a.threads)] + view
        r = subprocess.run(["perf", "record", "-q", "-F", "4000", "-o", data, "--"] + cmd,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            sys.exit("render_profile: perf record failed: " + r.stderr.strip()[-300:])
        script = subprocess.run(["perf", "script", "-i", data, "-F", "ip,dso", "--show-mmap-events"],
                                capture_output=True, text=True, check=True).stdout
    binary = os.path.realpath(a.wvol)
    counts, elsewhere, opened = collections.Counter(), 0, 0
    start = pgoff = None
    for line in script.splitlines():
        if "PERF_RECORD_MMAP" in line:
            # The executable's code mapping: [start(len) @ pgoff ...]: r-xp PATH. A position-
            # independent executable's samples are at start + (file address - pgoff).
            if "r-xp" in line and line.rstrip().endswith(binary):
                m = line.split("[", 1)[1]
                start = int(m.split("(", 1)[0], 16)
                pgoff = int(m.split("@ ", 1)[1].split()[0], 16)
            continue
        parts = line.split()
        if len(parts) < 2 or not parts[0].strip():
            continue
        if binary not in line or start is None:
            if "libz.so" in line:  # inflating a .gz raw volume: the open
                opened += 1
            else:
                elsewhere += 1
            continue
        counts[int(parts[0], 16) - start + pgoff] += 1
    ips = sorted(counts)
    out = subprocess.run(["addr2line", "-f", "-i", "-C", "-a", "-e", binary], input="\n".join(map(hex, ips)),
                         capture_output=True, text=True, check=True).stdout.splitlines()
    chains, cur = {}, None
    i = 0
    while i < len(out):
        if out[i].startswith("0x"):
            cur = int(out[i], 16)
            chains[cur] = []
            i += 1
            continue
        chains[cur].append(out[i])
        i += 2  # function, then file:line
    shares, unclassified = collections.Counter(), collections.Counter()
    for ip, n in counts.items():
        chain = chains.get(ip, [])
        ph = phase_of(chain)
        shares[ph] += n
        if ph == "other":
            unclassified[" < ".join(chain[:3]) if chain else "?"] += n
    shares["other"] += elsewhere
    shares["open"] += opened
    # Shares of the frames' time: the open's samples are left out (reported on their own).
    total = sum(shares.values())
    frames = total - shares["open"]
    order = ["decode", "bricks", "sampling", "shading", "compositing", "traversal", "other"]
    result = {k: round(100.0 * shares[k] / frames, 1) for k in order}
    if a.json:
        print(json.dumps({"input": a.input, "tf": a.tf, "view": a.view, "size": a.size, "samples": frames,
                          "open_samples": shares["open"], "shares_percent": result}))
    else:
        print(" | ".join(f"{k} {v}%" for k, v in result.items()) +
              f" (of {frames} samples; the open: {shares['open']} more)")
    for fn, n in unclassified.most_common(a.unclassified):
        print(f"  other: {100.0 * n / total:.1f}% {fn[:120]}", file=sys.stderr)
    if a.unclassified:
        print(f"  other: {100.0 * elsewhere / total:.1f}% outside the binary (kernel, libc, libz)", file=sys.stderr)


if __name__ == "__main__":
    main()
