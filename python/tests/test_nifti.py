"""Geometry against nibabel: a NIfTI encoded by the CLI opens with nibabel's affine (for
the (z, y, x) axis order), and an array encoded from Python decodes to a NIfTI with it."""
import subprocess

import numpy as np
import pytest

import wvol
from conftest import smooth_volume

import nibabel as nib  # noqa: E402  (the python dependency group installs it)


def oblique_affine():
    """Anisotropic spacing, a rotation about two axes, an offset: nothing an axis swap hides."""
    a, b = np.radians(20), np.radians(-35)
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ rx @ np.diag([0.7, 0.9, 2.5])
    m[:3, 3] = [-90.5, 30.25, 12.0]
    return m


def zyx(affine):
    """nibabel's (i, j, k) affine for the transposed, (z, y, x) array."""
    return affine[:, [2, 1, 0, 3]]


def test_nifti_encoded_by_the_cli_has_nibabels_affine(tool, tmp_path):
    data = smooth_volume((30, 26, 12), np.int16).T.copy()  # nibabel's (i, j, k) = (x, y, z)
    img = nib.Nifti1Image(data, oblique_affine())
    img.set_qform(oblique_affine(), code=1)
    img.set_sform(oblique_affine(), code=1)
    nii, out = tmp_path / "in.nii.gz", tmp_path / "out.wvol"
    nib.save(img, str(nii))
    subprocess.run([tool, "encode", str(nii), "-o", str(out), "--lossless", "-q"], check=True)
    v = wvol.open(str(out))
    assert v.shape == data.T.shape
    assert np.allclose(v.affine, zyx(nib.load(str(nii)).affine), atol=1e-5)
    assert np.array_equal(np.asarray(v), np.asanyarray(nib.load(str(nii)).dataobj).T)
    # A voxel's world position, both ways.
    i, j, k = 20, 5, 9
    assert np.allclose(v.affine @ [k, j, i, 1], img.affine @ [i, j, k, 1], atol=1e-5)


def test_array_encoded_from_python_decodes_to_nibabels_affine(tool, tmp_path):
    vol = smooth_volume((12, 26, 30), np.float32)
    out, nii = tmp_path / "py.wvol", tmp_path / "back.nii"
    wvol.encode(vol, str(out), lossless=True, affine=zyx(oblique_affine()))
    subprocess.run([tool, "decode", str(out), "-o", str(nii), "-q"], check=True)
    img = nib.load(str(nii))
    assert np.allclose(img.affine, oblique_affine(), atol=1e-5)
    assert np.array_equal(np.asanyarray(img.dataobj).T, vol)
