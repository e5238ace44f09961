"""A damaged onboard ephemeris file is refused naming the file, the array and what is wrong.

Truth: the file format (docs/interfaces.md: coef_<series> of shape (segments, 3, degree + 1)).
The damaged copies are the shipped file with one array replaced and the digest recomputed, as
a builder that wrote a wrong shape would sign it (an unsigned edit is caught by the digest).
"""

import numpy as np
import pytest

from ephemeris.onboard import OnboardEphemeris, OnboardEphemerisFileError, content_digest

SHIPPED = OnboardEphemeris.load_default().path


def _damaged(tmp_path, **replace):
    with np.load(SHIPPED, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.update(replace)
    arrays["digest"] = np.array(content_digest(arrays))
    out = tmp_path / "damaged.npz"
    np.savez(out, **arrays)
    return out


@pytest.mark.parametrize("shape", [(4, 3), (4, 2, 8), (4, 3, 1)])
def test_coefficients_of_the_wrong_shape_are_refused_by_name(tmp_path, shape):
    with np.load(SHIPPED, allow_pickle=False) as z:
        name = str(z["series"][0])
    path = _damaged(tmp_path, **{f"coef_{name}": np.zeros(shape)})
    with pytest.raises(OnboardEphemerisFileError) as err:
        OnboardEphemeris(path)
    text = str(err.value)
    assert str(path) in text and f"coef_{name} has shape {shape}" in text
    assert "expected (segments, 3, degree+1)" in text



def test_bodies_or_series_out_of_order_are_refused_naming_what_was_found_and_expected(tmp_path):
    # reference: docs/interfaces.md (rows in ephemeris.planets.GRAVITY_BODIES order, one
    # coef_<series> per series); a file with its lists reordered, signed as a builder would sign
    # it, must be refused with the file, the list found and the one expected, in one line
    from ephemeris.planets import GRAVITY_BODIES

    with np.load(SHIPPED, allow_pickle=False) as z:
        bodies = [str(b) for b in z["bodies"]]
        series = [str(s) for s in z["series"]]
    for name, found in (("bodies", bodies[::-1]), ("series", series[::-1])):
        path = _damaged(tmp_path, **{name: np.array(found)})
        with pytest.raises(OnboardEphemerisFileError) as err:
            OnboardEphemeris(path)
        text = str(err.value)
        assert "\n" not in text and str(path) in text
        assert f"{name} {tuple(found)}" in text
        expected = tuple(GRAVITY_BODIES) if name == "bodies" else tuple(series)
        assert str(expected) in text


def test_coefficients_short_of_the_window_or_not_finite_are_refused_by_name(tmp_path):
    # reference: docs/interfaces.md (each series covers the product's window, inclusive); a
    # series one segment short, or with a NaN, signed by its builder, is refused by its name
    with np.load(SHIPPED, allow_pickle=False) as z:
        name = str(z["series"][-1])
        coef = z[f"coef_{name}"]
    short = _damaged(tmp_path, **{f"coef_{name}": coef[:-1]})
    with pytest.raises(OnboardEphemerisFileError) as err:
        OnboardEphemeris(short)
    assert f"onboard ephemeris file {short}: coef_{name} does not cover the window;" in str(err.value)
    bad = coef.copy()
    bad[len(bad) // 2, 1, 0] = np.nan
    nan = _damaged(tmp_path, **{f"coef_{name}": bad})
    with pytest.raises(OnboardEphemerisFileError) as err:
        OnboardEphemeris(nan)
    assert f"onboard ephemeris file {nan}: coef_{name} holds non-finite values;" in str(err.value)
    assert "recreate it with" in str(err.value)
