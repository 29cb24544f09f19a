"""wvol.render and wvol.camera: the pixels `wvol render` writes, from Python."""
import subprocess

import numpy as np
import pytest

import wvol
from conftest import smooth_volume


@pytest.fixture(scope="module")
def head(tmp_path_factory):
    """A bright ball in HU (bone-like inside, soft tissue outside), not a cube."""
    z, y, x = np.meshgrid(np.linspace(-1, 1, 40), np.linspace(-1, 1, 48), np.linspace(-1, 1, 56), indexing="ij")
    r = np.sqrt(x * x + y * y + z * z)
    a = np.where(r < 0.5, 1200, np.where(r < 0.9, 40, -1000)).astype(np.int16)
    a = (a + smooth_volume(a.shape, np.int16) // 20).astype(np.int16)
    path = str(tmp_path_factory.mktemp("render") / "ball.wvol")
    wvol.encode(a, path, keep=10, spacing=(1.2, 1.0, 0.8))
    return path


def test_image_shape_and_content(head):
    v = wvol.open(head)
    img = wvol.render(v, tf="bone", size=(96, 64))
    assert img.shape == (64, 96, 4) and img.dtype == np.uint8
    assert img[..., 3].max() >= 250 and img[0, 0, 3] == 0  # opaque ball (rays stop at 0.99), empty corner
    assert len(np.unique(img.reshape(-1, 4), axis=0)) > 20


def test_same_pixels_as_the_cli(head, tool, tmp_path):
    from PIL import Image
    v = wvol.open(head)
    for tf, view, extra in [("bone", "left", []), ("skin", (30.0, 20.0), ["--azimuth", "30", "--elevation", "20"])]:
        img = wvol.render(v, tf=tf, size=(80, 60), view=view, threads=2)
        png = tmp_path / f"{tf}.png"
        args = [tool, "render", head, "-o", str(png), "--tf", tf, "--size", "80x60", "-T", "2"]
        args += ["--view", view] if isinstance(view, str) else extra
        subprocess.run(args, check=True, capture_output=True)
        assert np.array_equal(np.asarray(Image.open(png).convert("RGBA")), img), tf


def test_camera_dict_and_views(head):
    v = wvol.open(head)
    cam = wvol.camera(v, "front")
    assert set(cam) == {"eye", "at", "up", "orthographic", "fov", "ortho_half_height"}
    front = wvol.render(v, size=(48, 48))
    assert np.array_equal(wvol.render(v, size=(48, 48), camera=cam), front)
    assert np.array_equal(wvol.render(v, size=(48, 48), view=(0, 0)), front)
    assert not np.array_equal(wvol.render(v, size=(48, 48), view="top"), front)
    moved = dict(cam, eye=tuple(e * 2 for e in cam["eye"]))
    assert not np.array_equal(wvol.render(v, size=(48, 48), camera=moved), front)
    ortho = wvol.render(v, size=(48, 48), orthographic=True)
    assert ortho.shape == (48, 48, 4)


def test_levels_and_lod(head):
    v = wvol.open(head)
    full = wvol.render(v, tf="bone", size=(64, 64))
    coarse = wvol.render(v.level(2), tf="bone", size=(64, 64))  # a level renders at its lod
    assert np.array_equal(coarse, wvol.render(v, tf="bone", size=(64, 64), lod=2))
    assert not np.array_equal(coarse, full)
    assert wvol.render(v, tf="bone", size=(64, 64), lod="auto").shape == (64, 64, 4)


def test_render_errors(head, tmp_path):
    v = wvol.open(head)
    with pytest.raises(ValueError, match="no-such-preset"):
        wvol.render(v, tf="no-such-preset")
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(wvol.Error):
        wvol.render(v, tf=str(bad))
    with pytest.raises(ValueError):
        wvol.render(v, size=(0, 10))
    with pytest.raises(ValueError):
        wvol.render(v, lod=3)
    with pytest.raises(ValueError):
        wvol.render(v, view=(1, 2, 3))
    with pytest.raises(ValueError, match="unknown view 'sideways'"):
        wvol.render(v, view="sideways")
    with pytest.raises(ValueError, match="no field"):
        wvol.render(v, camera={"eye": (0, 0, 1), "zoom": 2})


def test_renderer_keeps_state_and_gives_the_same_pixels(head):
    v = wvol.open(head, cell_ranges=True)
    r = wvol.Renderer(v)
    for view, tf, lod in [("front", "skin", None), ((40, 10), "bone", 1), ("top", "bone", "auto")]:
        assert np.array_equal(r.render(tf=tf, size=(64, 48), view=view, lod=lod),
                              wvol.render(wvol.open(head), tf=tf, size=(64, 48), view=view, lod=lod))
    with pytest.raises(ValueError):
        r.render(size=(0, 1))
    with pytest.raises(ValueError, match="nope"):
        r.render(tf="nope")
    assert r.render(size=(16, 16)).shape == (16, 16, 4)  # still usable after errors


def test_one_renderer_from_many_threads(head):
    import threading
    v = wvol.open(head)
    r = wvol.Renderer(v)
    views = [(a, 15) for a in range(0, 360, 45)]
    want = {a: wvol.render(v, size=(40, 40), view=(a, 15)) for a, _ in views}
    got, errors = {}, []

    def work(view):
        try:
            got[view[0]] = r.render(size=(40, 40), view=view)
        except Exception as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=work, args=(view,)) for view in views]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and all(np.array_equal(got[a], want[a]) for a in want)
