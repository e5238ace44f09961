"""A malformed profile template is refused naming the file, the line and what is wrong.

Truth: the template format of ephemeris/profiles.py's docstring (`vonmises <centre> <FWHM>
<weight>`, `constant <weight>`, # comments), its documented domain (FWHM in (0, 1) cycles,
positive weights, a non-negative constant, at least one component or a constant) and the
error-message spec (README "Inputs we refuse": one line naming the file and the field).
"""

from __future__ import annotations

import pytest

from ephemeris.profiles import ProfileFileError, PulseProfile, VonMises


def _read(tmp_path, text):
    path = tmp_path / "bad.prof"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("body, line, reason", [
    ("# a note\nvonmises 0.1 0.05\n", 2,
     "expected 'vonmises centre fwhm weight' or 'constant weight', got 'vonmises 0.1 0.05'"),
    ("vonmises 0.1 0.05 1.0\nconstant 0.1 0.2\n", 2,
     "expected 'vonmises centre fwhm weight' or 'constant weight', got 'constant 0.1 0.2'"),
    ("vonmises 0.1 0.05 1.0\ngaussian 0.1 0.05 1.0\n", 2,
     "expected 'vonmises centre fwhm weight' or 'constant weight', got 'gaussian 0.1 0.05 1.0'"),
    ("vonmises 0.1 0.05 1.0\n\n  vonmises 0.5 wide 1.0  # second\n", 3,
     "bad number in 'vonmises 0.5 wide 1.0'"),
    ("constant lots\n", 1, "bad number in 'constant lots'"),
])
def test_a_bad_line_is_named_by_file_and_line(tmp_path, body, line, reason):
    path = _read(tmp_path, body)
    with pytest.raises(ProfileFileError) as err:
        PulseProfile.read(path)
    assert str(err.value) == f"{path}, line {line}: {reason}"


@pytest.mark.parametrize("body, reason", [
    ("# only a note\n", "a pulse profile needs at least one component"),
    ("vonmises 0.1 0.0 1.0\n", "component FWHM 0.0 must be in (0, 1) cycles"),
    ("vonmises 0.1 1.0 1.0\n", "component FWHM 1.0 must be in (0, 1) cycles"),
    ("vonmises 0.1 -0.1 1.0\n", "component FWHM -0.1 must be in (0, 1) cycles"),
    ("vonmises 0.1 0.05 0.0\n", "component weight 0.0 must be positive"),
    ("vonmises 0.1 0.05 -2\n", "component weight -2.0 must be positive"),
    ("vonmises 0.1 0.05 1.0\nconstant -0.5\n", "constant share must be >= 0"),
    ("constant 0.0\n", "a pulse profile needs at least one component"),
])
def test_a_template_outside_its_domain_is_named_by_file(tmp_path, body, reason):
    path = _read(tmp_path, body)
    with pytest.raises(ProfileFileError) as err:
        PulseProfile.read(path)
    assert str(err.value) == f"{path}: {reason}"


def test_the_domain_edges_inside_are_read(tmp_path):
    # FWHM just inside (0, 1), a constant alone (a flat template: f = 1, no half maximum)
    p = PulseProfile.read(_read(tmp_path, "vonmises 0.1 0.999 1.0\nvonmises 0.6 1e-3 1.0\n"))
    assert [c.fwhm for c in p.components] == [0.999, 1e-3]
    flat = PulseProfile.read(_read(tmp_path, "constant 2.0\n"))
    assert flat.components == () and flat.constant == 1.0
    assert flat.evaluate(0.3) == 1.0 and flat.derivative(0.3) == 0.0 and flat.fwhm() == 1.0
    assert repr(flat) == "PulseProfile('bad', 0 components)"
    assert repr(PulseProfile([VonMises(0.2, 0.1, 1.0)], name="x")) == "PulseProfile('x', 1 components)"
    with pytest.raises(ValueError, match="n_bins must be >= 1"):
        flat.sample(0)


def test_a_template_with_a_constant_is_written_and_read_back(tmp_path):
    # reference: the format of the module docstring ('vonmises c w weight', 'constant weight',
    # # notes): to_text then read gives the same normalised components, constant and notes
    p = PulseProfile([VonMises(0.2, 0.1, 3.0), VonMises(0.7, 0.3, 1.0)], constant=1.0,
                     name="x", source="made up\nfor the test")
    text = p.to_text()
    assert "constant 0.2\n" in text and text.startswith("# made up\n# for the test\n")
    path = _read(tmp_path, text)
    q = PulseProfile.read(path)
    assert q.constant == p.constant and q.components == p.components
    assert q.source == p.source
