"""vhm_head (512 x 512 x 245 int16 CT, keep 7, encoded by the ctest fixture) against its
original: slices, regions and levels from the compressed file, the error, the geometry."""
import gzip
import os
import re

import numpy as np
import pytest

import wvol

pytestmark = pytest.mark.data


@pytest.fixture(scope="module")
def vhm():
    v = wvol.open(os.environ["WVOL_VHM_HEAD_WVOL"])
    return v, np.asarray(v)


@pytest.fixture(scope="module")
def original():
    """The raw voxels the nhdr names, read with nothing of wvol's."""
    nhdr = os.path.join(os.environ["WVOL_DATA_DIR"], "vhm_head.nhdr")
    header = open(nhdr).read()
    sizes = [int(s) for s in re.search(r"^sizes:\s*(.*)$", header, re.M).group(1).split()]
    data_file = re.search(r"^data file:\s*(.*)$", header, re.M).group(1).strip()
    with gzip.open(os.path.join(os.path.dirname(nhdr), data_file)) as f:
        a = np.frombuffer(f.read(), dtype="<i2")
    return a.reshape(sizes[::-1]), header


def test_shape_and_facts(vhm):
    v, full = vhm
    assert v.shape == (245, 512, 512) and v.dtype == np.int16 and v.keep == 7
    assert full.shape == v.shape and v.info["ratio"] > 10


def test_axial_coronal_sagittal_and_regions(vhm):
    v, full = vhm
    for key in [122, (slice(None), 256), (Ellipsis, 256), (slice(None), slice(None), -1), (-1,)]:
        assert np.array_equal(v[key], full[key])
    rng = np.random.default_rng(5)
    for _ in range(50):
        z, y, x = rng.integers(0, [245 - 32, 512 - 32, 512 - 32])
        key = (slice(z, z + 32), slice(y, y + 32), slice(x, x + 32))
        assert np.array_equal(v[key], full[key])
    assert np.array_equal(v[::7, 100:400:3, ::-5], full[::7, 100:400:3, ::-5])


def test_error_against_the_original(vhm, original):
    v, full = vhm
    a, _ = original
    m = wvol.metrics(a, full)
    assert 0 < m["rmse"] < 20 and m["psnr_db"] > 55
    e = full.astype(np.int32) - a
    assert m["max_abs_error"] == np.abs(e).max()
    assert m["rmse"] == pytest.approx(np.sqrt((e.astype(np.float64) ** 2).mean()))


def test_spacing_is_the_nhdr_one(vhm, original):
    v, _ = vhm
    _, header = original
    match = re.search(r"^space directions:\s*(.*)$", header, re.M)
    if match:
        cols = [np.array([float(t) for t in c.strip("() ").split(",")]) for c in match.group(1).split(") (")]
        want = tuple(float(np.linalg.norm(c)) for c in cols[::-1])
    else:
        want = tuple(float(s) for s in re.search(r"^spacings:\s*(.*)$", header, re.M).group(1).split()[::-1])
    assert v.spacing == pytest.approx(want)


def test_levels_of_the_real_volume(vhm):
    v, full = vhm
    l2 = np.asarray(v.level(2))
    assert l2.shape == (62, 128, 128)
    # The mean of the decoded values before their rounding to int16 (each up to 0.5 off),
    # rounded (0.5 more). The last z cell is partly padding: left out.
    blocks = full[:244].astype(np.float64).reshape(61, 4, 128, 4, 128, 4)
    cells = blocks.mean(axis=(1, 3, 5))
    # Where the file's output range clamped a voxel (it holds the input's minimum or
    # maximum), the level is the clamped average instead: only inside the range.
    lo, hi = full.min(), full.max()
    clamped = ((blocks == lo) | (blocks == hi)).any(axis=(1, 3, 5))
    assert np.abs(l2[:61] - cells)[~clamped].max() <= 1.0
    assert clamped.sum() < clamped.size
    assert l2.min() >= lo and l2.max() <= hi
    assert np.array_equal(v.level(1)[60, 100:140], np.asarray(v.level(1))[60, 100:140])


def test_block_ranges_bound_the_voxels(vhm):
    v, full = vhm
    pad = np.pad(full, ((0, 256 - 245), (0, 0), (0, 0)), mode="edge").reshape(16, 16, 32, 16, 32, 16)
    assert np.all(v.block_min <= pad.min(axis=(1, 3, 5))) and np.all(v.block_max >= pad.max(axis=(1, 3, 5)))
    assert np.array_equal(v.block_min[:15], pad.min(axis=(1, 3, 5))[:15])
