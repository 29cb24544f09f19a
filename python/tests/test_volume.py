"""wvol.Volume's attributes, geometry, levels, block ranges, histogram and concurrency."""
import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import wvol
from conftest import SHAPE, smooth_volume


def test_array_like_attributes(encoded):
    a, path = encoded[("uint16", "lossy")]
    v = wvol.open(path)
    assert v.shape == SHAPE and len(v) == SHAPE[0] and v.ndim == 3
    assert v.dtype == np.uint16 and v.size == a.size and v.nbytes == a.nbytes
    assert v.keep == 10 and not v.lossless and v.scene is None and v.lod == 0
    assert v.path == path and "shape=(37, 50, 23)" in repr(v)
    assert np.asarray(v).shape == SHAPE
    assert np.asarray(v, dtype=np.float64).dtype == np.float64
    assert v.info["ratio"] > 1 and v.info["file_bytes"] > 0
    lv = wvol.open(encoded[("uint8", "lossless")][1])
    assert lv.lossless and lv.keep is None


def test_geometry_and_affine(tmp_path):
    a = np.zeros((20, 24, 28), np.int16)
    c, s = math.cos(0.3), math.sin(0.3)
    # Column a: the LPS direction of array axis a (z, y, x).
    direction = np.array([[0, -s, c], [0, c, s], [1, 0, 0]], float)
    path = str(tmp_path / "g.wvol")
    wvol.encode(a, path, spacing=(3.0, 0.8, 0.6), origin=(10.0, -20.0, 30.0), direction=direction)
    v = wvol.open(path)
    assert v.spacing == pytest.approx((3.0, 0.8, 0.6))
    assert v.origin == pytest.approx((10.0, -20.0, 30.0))
    assert np.allclose(v.direction, direction)
    # affine maps (z, y, x, 1) to RAS: the LPS point origin + D diag(spacing) idx, x and y negated.
    idx = np.array([5.0, 7.0, 11.0])
    lps = np.array([10.0, -20.0, 30.0]) + direction @ (np.array([3.0, 0.8, 0.6]) * idx)
    ras = lps * [-1, -1, 1]
    assert np.allclose(v.affine @ np.append(idx, 1), np.append(ras, 1))
    # The same geometry given as an affine.
    path2 = str(tmp_path / "g2.wvol")
    wvol.encode(a, path2, affine=v.affine)
    v2 = wvol.open(path2)
    assert np.allclose(v2.affine, v.affine) and v2.spacing == pytest.approx(v.spacing)


def test_levels_shape_spacing_origin(encoded):
    _, path = encoded[("float32", "lossy")]
    v = wvol.open(path)
    for level in (1, 2):
        lv = v.level(level)
        f = 2 ** level
        assert lv.lod == level
        assert lv.shape == tuple(-(-n // f) for n in SHAPE)
        assert lv.spacing == pytest.approx(tuple(s * f for s in v.spacing))
        # A level-l value sits at the centre of its 2^l voxels.
        shift = (f - 1) / 2
        want = np.array(v.origin) + v.direction @ (np.array(v.spacing) * shift)
        assert lv.origin == pytest.approx(tuple(want))
        assert np.allclose(lv.affine @ [0, 0, 0, 1], v.affine @ [shift, shift, shift, 1])
    with pytest.raises(ValueError):
        v.level(3)


def test_level_2_is_the_cell_mean_of_the_decoded_values(tmp_path):
    from conftest import smooth_volume
    a = smooth_volume((32, 32, 32), np.float32)
    path = str(tmp_path / "f.wvol")
    wvol.encode(a, path, keep=5)
    v = wvol.open(path)
    full = np.asarray(v).astype(np.float64)
    cells = full.reshape(8, 4, 8, 4, 8, 4).mean(axis=(1, 3, 5))
    assert np.allclose(np.asarray(v.level(2)), cells, atol=1e-5)
    groups = full.reshape(16, 2, 16, 2, 16, 2).mean(axis=(1, 3, 5))
    assert np.allclose(np.asarray(v.level(1)), groups, atol=1e-5)


def test_block_ranges_are_the_decoded_ranges(tmp_path):
    from conftest import smooth_volume
    a = smooth_volume((32, 48, 16), np.int16)
    path = str(tmp_path / "b.wvol")
    wvol.encode(a, path, keep=3)
    v = wvol.open(path)
    full = np.asarray(v)
    blocks = full.reshape(2, 16, 3, 16, 1, 16)
    assert v.block_min.shape == (2, 3, 1) and v.block_min.dtype == np.float32
    assert np.array_equal(v.block_min, blocks.min(axis=(1, 3, 5)))
    assert np.array_equal(v.block_max, blocks.max(axis=(1, 3, 5)))


def test_histogram_from_headers(encoded):
    _, path = encoded[("int16", "lossy")]
    v = wvol.open(path)
    counts, edges = v.histogram(bins=32)
    assert counts.shape == (32,) and edges.shape == (33,)
    assert counts.sum() == v.size
    assert edges[0] == v.block_min.min() and edges[-1] == pytest.approx(v.block_max.max())
    # Counted from cell averages: close to the voxels' histogram, not equal to it.
    full_counts, _ = np.histogram(np.asarray(v), bins=edges)
    assert np.abs(np.cumsum(counts) - np.cumsum(full_counts)).max() < 0.1 * v.size


def test_lazily_opened_slices_equal_eager_ones(encoded):
    for dtype, mode in (("int16", "lossy"), ("float32", "lossless")):
        _, path = encoded[(dtype, mode)]
        eager = wvol.open(path)
        lazy = wvol.open(path, cache_bytes=1)  # smaller than a chunk: every other read evicts
        full = np.asarray(eager)
        assert np.array_equal(np.asarray(lazy), full)
        assert np.array_equal(lazy[5], full[5]) and np.array_equal(lazy[:, 7, ::3], full[:, 7, ::3])
        assert np.array_equal(wvol.open(path, cache_bytes=1 << 30)[2:9], full[2:9])


def test_eight_threads_slicing_one_volume(encoded):
    _, path = encoded[("int16", "lossy")]
    v = wvol.open(path)
    full = np.asarray(v)
    rng = np.random.default_rng(7)
    keys = []
    for _ in range(200):
        z0, y0, x0 = rng.integers(0, [30, 40, 16])
        keys.append((slice(z0, z0 + rng.integers(1, 8)), slice(y0, None, rng.integers(1, 4)), slice(x0, x0 + 7)))
        keys.append(int(rng.integers(0, 37)))
        keys.append((slice(None), int(rng.integers(0, 50)), slice(None, None, -2)))
    barrier = threading.Barrier(8)
    failures = []

    def work(t):
        barrier.wait()
        for key in keys[t::2]:
            if not np.array_equal(v[key], full[key]):
                failures.append((t, key))

    threads = [threading.Thread(target=work, args=(t,)) for t in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not failures


def test_decoding_releases_the_gil(tmp_path):
    # Python spins in the main thread while another decodes: with the GIL released it spins
    # through the whole decode; held, only for the interpreter's switch interval (0.5 ms here).
    a = smooth_volume((160, 160, 160), np.float32)
    path = str(tmp_path / "gil.wvol")
    wvol.encode(a, path, keep=50)
    v = wvol.open(path, threads=1)
    t0 = time.perf_counter()
    np.asarray(v)
    decode_s = time.perf_counter() - t0
    spins, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 0.05:
        spins += 1
    rate = spins / (time.perf_counter() - t0)
    done = threading.Event()
    t = threading.Thread(target=lambda: (np.asarray(v), done.set()))
    spins = 0
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    try:
        t.start()
        while not done.is_set():
            spins += 1
        t.join()
    finally:
        sys.setswitchinterval(interval)
    assert decode_s > 0.01, "the volume decodes too fast for this test to tell"
    assert spins > 0.5 * rate * decode_s, (spins, rate, decode_s)


def test_default_placement_is_the_files_default(tool, tmp_path):
    """No direction given: array axes (z, y, x) lie along LPS (z, y, x), as in a file the
    CLI writes without geometry, so a round trip through Python keeps the affine."""
    nhdr, cli = tmp_path / "p.nhdr", tmp_path / "cli.wvol"
    subprocess.run([tool, "phantom", "--size", "24", "-o", str(nhdr), "-q"], check=True)
    subprocess.run([tool, "encode", str(nhdr), "-o", str(cli), "-q"], check=True)
    v = wvol.open(str(cli))
    assert np.array_equal(v.direction, np.eye(3)[:, ::-1])
    again = tmp_path / "py.wvol"
    wvol.encode(np.asarray(v), str(again), spacing=v.spacing, origin=v.origin)
    assert np.allclose(wvol.open(str(again)).affine, v.affine)
    assert np.array_equal(wvol.open(str(again)).direction, v.direction)
