#!/usr/bin/env python3
"""A turntable GIF: the volume ray-cast by a wvol.Renderer from a circle of azimuths.

    /usr/bin/python3 turntable_gif.py head.wvol head.gif [--frames 36] [--size 256] [--tf skin]

Each frame is rendered straight from the compressed file (no full decode) at
view=(azimuth, elevation), the camera orbiting the patient's +z axis from the front.
GIF has no partial transparency, so the straight-alpha frames are composited over black.
"""
import argparse
import sys
import time

import imageio
import numpy as np
import wvol


def over_black(rgba):
    """RGB of straight-alpha sRGB pixels over black (alpha-weighted, in 8 bits)."""
    rgb = rgba[..., :3].astype(np.uint16) * rgba[..., 3:4]
    return ((rgb + 127) // 255).astype(np.uint8)


def gif_duration(seconds):
    """imageio 2.28 moved GIF writing to its v3 Pillow plugin, which takes milliseconds."""
    major, minor = (int(p) for p in imageio.__version__.split(".")[:2])
    return seconds * 1000 if (major, minor) >= (2, 28) else seconds


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("input", help=".wvol file")
    p.add_argument("output", help=".gif to write")
    p.add_argument("--frames", type=int, default=36, help="frames in the turn (default 36)")
    p.add_argument("--size", type=int, default=256, help="width and height in pixels (default 256)")
    p.add_argument("--tf", default="skin", help="skin, bone, muscle, or a ParaView JSON / Slicer XML file")
    p.add_argument("--elevation", type=float, default=15.0, help="degrees above the horizontal (default 15)")
    p.add_argument("--lod", default=None, choices=["0", "1", "2", "auto"], help="level of detail (default 0)")
    p.add_argument("--fps", type=float, default=12.0, help="GIF frames per second (default 12)")
    args = p.parse_args(argv)
    if args.frames < 1 or args.size < 1:
        p.error("--frames and --size must be positive")
    lod = None if args.lod is None else args.lod if args.lod == "auto" else int(args.lod)

    try:
        v = wvol.open(args.input, cell_ranges=True)  # finer culling: faster frames
    except wvol.Error as e:
        print(f"turntable_gif: {e}", file=sys.stderr)
        return 1
    renderer = wvol.Renderer(v)  # keeps the octree and scratch memory from frame to frame
    frames, seconds = [], []
    for f in range(args.frames):
        azimuth = 360.0 * f / args.frames
        t0 = time.perf_counter()
        rgba = renderer.render(tf=args.tf, size=(args.size, args.size), view=(azimuth, args.elevation), lod=lod)
        seconds.append(time.perf_counter() - t0)
        frames.append(over_black(rgba))
    imageio.mimsave(args.output, frames, duration=gif_duration(1.0 / args.fps), loop=0)
    s = np.array(seconds)
    print(f"{args.frames} frames of {args.size}x{args.size} ({args.tf}): {s.mean() * 1e3:.1f} ms per frame "
          f"(first {s[0] * 1e3:.1f} ms, fastest {s.min() * 1e3:.1f} ms) -> {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
