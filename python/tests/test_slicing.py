"""Every indexing form against numpy's answer on the decoded array, at every level."""
import numpy as np
import pytest

import wvol

KEYS = [
    5, -1, np.int64(3), (2, 7), (2, 7, 9), (-1, -2, -3), (0, 0, 0),
    (slice(None), 7), (slice(None), slice(None), 4), (Ellipsis, 4), (3, Ellipsis), (Ellipsis,),
    (slice(3, 30), slice(10, 40), slice(2, 20)),
    (slice(None, None, 2),), (slice(None, None, 3), slice(1, None, 5)), (slice(None, None, 17), slice(None, None, 9), 3),
    (slice(None, None, -1),), (slice(30, 2, -3), slice(None, None, -7), slice(-1, 0, -2)),
    (slice(-10, None), slice(None, -5), slice(-20, -3)),
    (slice(5, 5),), (slice(100, 200),), (slice(None), slice(None), slice(22, 23)),
    ([3, 1, 3],), (slice(None), [0, 49, 7]), (2, slice(None), np.array([22, 0, 11, 11])), (Ellipsis, [1, -1]),
    (slice(0, 37, 4), slice(0, 50, 4), slice(0, 23, 4)),
]


def key_id(k):
    return repr(k).replace(" ", "")


@pytest.mark.parametrize("key", KEYS, ids=key_id)
@pytest.mark.parametrize("level", [0, 1, 2])
def test_every_slice_form(lossy_i16, key, level):
    v, _ = lossy_i16
    lv = v.level(level)
    full = np.asarray(lv)
    try:
        want = full[key]
    except IndexError:  # a key past a coarse level's end: the same error as numpy's
        with pytest.raises(IndexError):
            lv[key]
        return
    got = lv[key]
    assert np.shape(got) == np.shape(want)
    assert np.asarray(got).dtype == full.dtype
    assert np.array_equal(got, want)


def test_single_value_is_a_numpy_scalar(lossy_i16):
    v, full = lossy_i16
    s = v[4, 5, 6]
    assert isinstance(s, np.int16) and s == full[4, 5, 6]


def test_one_thread_and_many_agree(encoded):
    a, path = encoded[("float32", "lossy")]
    v1, vn = wvol.open(path, threads=1), wvol.open(path, threads=4)
    for key in [(slice(None, None, 3),), (slice(None), slice(None, None, -5)), 7, (slice(2, 30), 3, slice(None))]:
        assert np.array_equal(v1[key], vn[key])


@pytest.mark.parametrize("key,error", [
    ((0, 0, 0, 0), "too many indices"),
    (37, "out of bounds for axis 0 with size 37"),
    ((0, -51), "out of bounds for axis 1"),
    ((0, 0, 23), "out of bounds for axis 2"),
    ((None,), "newaxis"),
    ((Ellipsis, Ellipsis), "single ellipsis"),
    (True, "boolean"),
    (([1, 2], [3, 4]), "at most one index array"),
    ((np.zeros((2, 2), int),), "1-D"),
    ((np.zeros(37, bool),), "boolean masks"),
    ((slice(None), "a"), "valid indices"),
    (([0, 50],), None),  # in range on axis 0? 50 is not: out of bounds
])
def test_bad_keys_raise_index_error(lossy_i16, key, error):
    v, _ = lossy_i16
    with pytest.raises(IndexError) as e:
        v[key]
    if error:
        assert error in str(e.value)


def test_slice_step_zero_is_numpys_error(lossy_i16):
    v, _ = lossy_i16
    with pytest.raises(ValueError, match="slice step cannot be zero"):
        v[::0]
