"""Shared fixtures: small generated volumes encoded once per session."""
import os

import numpy as np
import pytest

import wvol


def pytest_configure(config):
    config.addinivalue_line("markers", "data: reads vhm_head (the ctest fixture's .wvol)")


def smooth_volume(shape, dtype, seed=1):
    """A CT-like field: smooth blobs plus a little noise, scaled into the dtype's range."""
    rng = np.random.default_rng(seed)
    z, y, x = np.meshgrid(*(np.linspace(-1, 1, n) for n in shape), indexing="ij")
    f = np.exp(-4 * (x * x + y * y + z * z)) + 0.5 * np.sin(5 * x + 3 * y) * np.cos(4 * z)
    f = f + 0.02 * rng.standard_normal(shape)
    f = (f - f.min()) / (f.max() - f.min())
    if dtype == np.uint8:
        return (f * 255).astype(np.uint8)
    if dtype == np.int16:
        return (f * 3000 - 1000).astype(np.int16)
    if dtype == np.uint16:
        return (f * 60000).astype(np.uint16)
    return (f * 2 - 0.5).astype(np.float32)


DTYPES = [np.uint8, np.int16, np.uint16, np.float32]
# Not a multiple of 16 (edge blocks with padding) and not a cube, so axes cannot be confused.
SHAPE = (37, 50, 23)


@pytest.fixture(scope="session")
def tool():
    path = os.environ.get("WVOL_TOOL", "")
    if not os.path.isfile(path):
        pytest.fail("WVOL_TOOL must name the wvol CLI (ctest sets it)")
    return path


@pytest.fixture(scope="session")
def encoded(tmp_path_factory):
    """{(dtype name, 'lossy'|'lossless'): (original array, path)}."""
    out = {}
    d = tmp_path_factory.mktemp("encoded")
    for dt in DTYPES:
        a = smooth_volume(SHAPE, dt)
        for mode in ("lossy", "lossless"):
            path = str(d / f"{np.dtype(dt).name}_{mode}.wvol")
            wvol.encode(a, path, keep=10, lossless=(mode == "lossless"), spacing=(2.0, 0.7, 0.5))
            out[(np.dtype(dt).name, mode)] = (a, path)
    return out


@pytest.fixture(scope="session")
def lossy_i16(encoded):
    a, path = encoded[("int16", "lossy")]
    v = wvol.open(path)
    return v, np.asarray(v)
