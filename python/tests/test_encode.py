"""wvol.encode from every dtype and memory order, wvol.read, wvol.metrics, and the errors."""
import math
import os

import numpy as np
import pytest

import wvol
from conftest import DTYPES, SHAPE, smooth_volume


class ArrayLike:
    """Not an ndarray: only __array__, as xarray, dask and nibabel's proxies offer."""

    def __init__(self, a):
        self.a = a

    def __array__(self, dtype=None):
        return self.a if dtype is None else self.a.astype(dtype)


def file_bytes(path):
    with open(path, "rb") as f:
        return f.read()


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
def test_lossless_round_trip_every_dtype(encoded, dtype):
    a, path = encoded[(np.dtype(dtype).name, "lossless")]
    assert np.array_equal(wvol.read(path), a)
    assert np.array_equal(np.asarray(wvol.open(path)), a)


@pytest.mark.parametrize("dtype", DTYPES, ids=lambda d: np.dtype(d).name)
@pytest.mark.parametrize("lossless", [False, True], ids=["lossy", "lossless"])
def test_every_order_makes_the_same_file(tmp_path, dtype, lossless):
    a = smooth_volume(SHAPE, dtype, seed=3)
    forms = {
        "C": a,
        "F": np.asfortranarray(a),
        "strided": np.repeat(a, 2, axis=2)[:, :, ::2],
        "swapped": a.astype(a.dtype.newbyteorder()),
        "__array__": ArrayLike(a),
    }
    assert not forms["F"].flags.c_contiguous and not forms["strided"].flags.c_contiguous
    files = {}
    for name, form in forms.items():
        path = str(tmp_path / f"{name}.wvol")
        stats = wvol.encode(form, path, keep=7, lossless=lossless)
        assert stats["file_bytes"] == os.path.getsize(path)
        files[name] = file_bytes(path)
    assert all(b == files["C"] for b in files.values())


def test_encode_stats_match_metrics(tmp_path):
    a = smooth_volume((40, 40, 40), np.int16)
    path = str(tmp_path / "s.wvol")
    stats = wvol.encode(a, path, keep=5)
    assert stats["original_bytes"] == a.nbytes and stats["ratio"] == pytest.approx(a.nbytes / stats["file_bytes"])
    m = wvol.metrics(a, wvol.read(path))
    assert m["rmse"] == pytest.approx(stats["rmse"], rel=1e-9)
    assert m["max_abs_error"] == stats["max_abs_error"]
    assert m["psnr_db"] == pytest.approx(stats["psnr_db"], rel=1e-9)


def test_metrics_against_numpy():
    rng = np.random.default_rng(2)
    a = rng.integers(-1000, 2000, (20, 30, 17)).astype(np.int16)
    b = (a + rng.integers(-3, 4, a.shape)).astype(np.int16)
    m = wvol.metrics(a, b)
    e = b.astype(float) - a
    assert m["rmse"] == pytest.approx(math.sqrt((e ** 2).mean()))
    assert m["max_abs_error"] == np.abs(e).max() and m["mean_error"] == pytest.approx(e.mean())
    assert m["psnr_db"] == pytest.approx(20 * math.log10((a.max() - a.min()) / m["rmse"]))
    assert m["voxels"] == a.size and m["original_min"] == a.min() and m["original_max"] == a.max()
    same = wvol.metrics(a, a)
    assert same["rmse"] == 0 and same["psnr_db"] == math.inf
    with pytest.raises(ValueError, match="shape"):
        wvol.metrics(a, b[:, :, :16])
    with pytest.raises(ValueError, match="dtype"):
        wvol.metrics(a, b.astype(np.uint16))


def test_metrics_take_a_volume(encoded):
    a, path = encoded[("float32", "lossy")]
    assert wvol.metrics(a, wvol.open(path))["rmse"] == wvol.metrics(a, wvol.read(path))["rmse"]


def test_scene_is_recorded(tmp_path):
    a = smooth_volume((32, 32, 32), np.int16)
    path = str(tmp_path / "scene.wvol")
    stats = wvol.encode(a, path, keep=7, scene=["bone"])
    scene = wvol.open(path).scene
    assert scene["transfer_functions"] == ["bone"] and scene["visible"]
    assert stats["hidden_blocks"] >= 0


def test_existing_file_needs_overwrite(tmp_path):
    a = smooth_volume((16, 16, 16), np.uint8)
    path = str(tmp_path / "o.wvol")
    wvol.encode(a, path)
    with pytest.raises(wvol.Error, match="already exists .pass overwrite=True") as e:
        wvol.encode(a, path)
    assert e.value.code == "io"
    wvol.encode(a + 1, path, overwrite=True, lossless=True)
    assert np.array_equal(wvol.read(path), a + 1)


@pytest.mark.parametrize("keep", [0, -1, 101, float("nan")])
def test_bad_keep_is_value_error(tmp_path, keep):
    with pytest.raises(ValueError, match="keep"):
        wvol.encode(np.zeros((8, 8, 8), np.int16), str(tmp_path / "k.wvol"), keep=keep)
    assert not os.listdir(tmp_path)


@pytest.mark.parametrize("dtype", [np.float64, np.int32, np.int8, np.bool_, np.complex64])
def test_unsupported_dtype_is_value_error(tmp_path, dtype):
    with pytest.raises(ValueError, match="wvol stores uint8, int16, uint16 and float32"):
        wvol.encode(np.zeros((8, 8, 8), dtype), str(tmp_path / "d.wvol"))


@pytest.mark.parametrize("shape", [(8, 8), (2, 8, 8, 8), ()])
def test_not_3d_is_value_error(tmp_path, shape):
    with pytest.raises(ValueError, match="3-D"):
        wvol.encode(np.zeros(shape, np.int16), str(tmp_path / "n.wvol"))


def test_bad_geometry_is_value_error(tmp_path):
    a = np.zeros((8, 8, 8), np.int16)
    with pytest.raises(ValueError):
        wvol.encode(a, str(tmp_path / "g.wvol"), spacing=(1, 0, 1))
    with pytest.raises(ValueError):
        wvol.encode(a, str(tmp_path / "g.wvol"), direction=np.eye(4))


def test_bad_paths_and_files(tmp_path, encoded):
    with pytest.raises(wvol.Error, match="nope.wvol") as e:
        wvol.open(str(tmp_path / "nope.wvol"))
    assert e.value.code == "io"
    good = file_bytes(encoded[("int16", "lossy")][1])
    cases = {
        "truncated": (good[: len(good) // 2], {"truncated", "corrupt", "checksum-mismatch"}),
        "flipped": (good[:len(good) // 2] + bytes([good[len(good) // 2] ^ 0x40]) + good[len(good) // 2 + 1:],
                    {"checksum-mismatch", "corrupt"}),
        "not_wvol": (b"P6\n" + bytes(200), {"bad-magic", "truncated"}),
        "empty": (b"", {"truncated", "bad-magic"}),
    }
    for name, (data, codes) in cases.items():
        path = tmp_path / f"{name}.wvol"
        path.write_bytes(data)
        with pytest.raises(wvol.Error) as e:
            wvol.read(str(path))
        assert e.value.code in codes, (name, e.value.code, str(e.value))
        assert str(path) in str(e.value)
    with pytest.raises(wvol.Error):
        wvol.encode(np.zeros((8, 8, 8), np.int16), str(tmp_path / "no_such_dir" / "x.wvol"))


def test_corrupted_files_raise_and_never_crash(tmp_path, encoded):
    """Bytes flipped all over a file: every open either fails with wvol.Error or gives a
    volume that decodes (checksums catch nearly all); the interpreter survives each."""
    good = bytearray(file_bytes(encoded[("float32", "lossy")][1]))
    rng = np.random.default_rng(11)
    failures = 0
    for n in range(150):
        bad = bytearray(good)
        for at in rng.integers(0, len(bad), 1 + n % 3):
            bad[at] ^= 1 << int(rng.integers(0, 8))
        path = tmp_path / f"c{n}.wvol"
        path.write_bytes(bytes(bad[: len(bad) - int(rng.integers(0, 2)) * int(rng.integers(1, 64))]))
        try:
            v = wvol.open(str(path))
            np.asarray(v)
            v[::3, 5]
        except wvol.Error as e:
            assert str(path) in str(e) and e.code
            failures += 1
    assert failures > 100
