#!/usr/bin/env python3
"""Random access into a compressed volume: axial slices and 64^3 regions, decoded on demand.

Generates a smooth, CT-like int16 volume of SIZE^3 voxels (a head: air, skin, skull, brain,
ventricles, a nose), encodes it to .wvol, then reads it back the way a viewer would:
every axial slice v[k], a few coronal and sagittal ones, and random 64^3 regions, printing
slices/s and MB/s of decoded voxels. Only the cells a selection covers are decoded, so the
whole file never has to be expanded in memory.

    /usr/bin/python3 slice_loop.py --size 1024 --work /tmp/wvol_demo   # a 2 GiB volume

With --work the .wvol is kept and reused by the next run of the same size and keep. The
raw voxels are generated in slabs into a memory-mapped scratch file there (removed after
the encode), so generating needs little memory; the encoder itself peaks at about twice
the volume's bytes (some 4 GiB at 1024^3, 2 min in all on 2 cores). `wvol phantom --size N
-o head.nhdr` then `wvol encode head.nhdr -o head.wvol` is the command-line way to a
similar volume.
"""
import argparse
import os
import shutil
import sys
import tempfile
import time

import numpy as np
import wvol


def soft_inside(r, r0, width):
    """1 inside radius r0, 0 outside, a linear ramp `width` wide: smooth edges, as a scanner's."""
    return np.clip((r0 - r) / width + 0.5, 0.0, 1.0)


def head_slab(z0, z1, n):
    """HU values of slices z0..z1 of the synthetic head (axes z, y, x, normalised to [-1, 1])."""
    c = (np.arange(n, dtype=np.float32) + 0.5) / n * 2 - 1
    z, y, x = c[z0:z1, None, None], c[None, :, None], c[None, None, :]
    w = 4.0 / n  # edges about two voxels wide at any size
    r = np.sqrt((x / 0.72) ** 2 + (y / 0.85) ** 2 + (z / 0.9) ** 2)
    nose = np.sqrt((x / 0.08) ** 2 + ((y + 0.85) / 0.12) ** 2 + ((z + 0.1) / 0.2) ** 2)  # at -y: anterior
    ventricles = np.sqrt(((np.abs(x) - 0.12) / 0.07) ** 2 + (y / 0.3) ** 2 + ((z - 0.1) / 0.15) ** 2)
    hu = -1000 + 1040 * np.maximum(soft_inside(r, 1.0, w), soft_inside(nose, 1.0, 4 * w))
    hu += 960 * (soft_inside(r, 0.94, w) - soft_inside(r, 0.87, w))  # skull: a shell of bone
    hu -= 8 * soft_inside(r, 0.87, w)  # brain, a little darker than skin
    hu -= 25 * soft_inside(ventricles, 1.0, 8 * w)
    hu += 6 * np.sin(9 * x) * np.sin(7 * y) * np.cos(5 * z) * soft_inside(r, 0.87, w)  # grey/white texture
    return np.rint(hu).astype(np.int16)


def make_volume(path, n, keep, threads):
    """Writes the n^3 head to `path`, through a memory-mapped scratch file beside it."""
    scratch = path + ".raw"
    raw = np.memmap(scratch, dtype=np.int16, mode="w+", shape=(n, n, n))
    t0 = time.perf_counter()
    slab = max(1, (16 << 20) // (4 * n * n))  # 16 MB per float32 temporary, a few alive at once
    for z0 in range(0, n, slab):
        raw[z0:z0 + slab] = head_slab(z0, min(n, z0 + slab), n)
    print(f"generated {n}^3 int16 ({raw.nbytes / 2**20:.0f} MiB) in {time.perf_counter() - t0:.1f} s")
    # The encoder reads the memmap in place (C-ordered int16: no copy). Column a of
    # `direction` is array axis a's LPS direction: z superior, y posterior, x left.
    stats = wvol.encode(raw, path, keep=keep, spacing=(0.5, 0.5, 0.5), direction=np.eye(3)[:, ::-1],
                        threads=threads)
    print(f"encoded keep={keep}%: ratio {stats['ratio']:.1f}:1, PSNR {stats['psnr_db']:.1f} dB, "
          f"{stats['seconds']:.1f} s")
    del raw
    os.remove(scratch)


def timed(v, what, keys):
    """Reads v[key] for every key; prints reads/s and MB/s of decoded voxels."""
    t0, nbytes = time.perf_counter(), 0
    for key in keys:
        nbytes += v[key].nbytes
    seconds = time.perf_counter() - t0
    print(f"{what:<26} {len(keys):5d} in {seconds:6.2f} s: {len(keys) / seconds:8.1f}/s, "
          f"{nbytes / seconds / 1e6:8.1f} MB/s decoded")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=1024, help="voxels along each axis (default 1024)")
    p.add_argument("--keep", type=float, default=7.0, help="percent of detail coefficients kept (default 7)")
    p.add_argument("--work", help="folder for the .wvol, kept and reused (default: a temporary one)")
    p.add_argument("--regions", type=int, default=200, help="random 64^3 regions to read (default 200)")
    p.add_argument("--threads", type=int, default=0, help="decoding threads (0: all cores)")
    args = p.parse_args(argv)
    if args.size < 16:
        p.error("--size must be at least 16")

    work = args.work or tempfile.mkdtemp(prefix="wvol_slice_loop_")
    os.makedirs(work, exist_ok=True)
    path = os.path.join(work, f"head_{args.size}_keep{args.keep:g}.wvol")
    try:
        if os.path.exists(path):
            print(f"reusing {path}")
        else:
            make_volume(path, args.size, args.keep, args.threads)
        v = wvol.open(path, threads=args.threads)
        print(v)
        n, side = args.size, min(64, args.size)
        picks = np.linspace(0, n - 1, min(n, 32)).astype(int)
        corners = np.random.default_rng(0).integers(0, n - side + 1, size=(args.regions, 3))
        timed(v, "axial slices v[k]", list(range(n)))  # each crosses one layer of 4^3 cells
        timed(v, "coronal slices v[:, j]", [(slice(None), j) for j in picks])
        timed(v, "sagittal slices v[..., i]", [(Ellipsis, i) for i in picks])
        timed(v, f"random {side}^3 regions", [tuple(slice(c, c + side) for c in cs) for cs in corners])

        # v is array-like ((z, y, x) shape, dtype, ndim, __getitem__ with slices), which is
        # what napari takes for lazy data: it should page through v decoding one slice at a
        # time (not tried here):
        #   import napari; napari.view_image(v, contrast_limits=(-200, 300), scale=v.spacing)
        #   napari.run()
    finally:
        if not args.work:
            shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
