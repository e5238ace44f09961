"""The .par key survey skips comment lines as TEMPO does, and only those.

TEMPO's par format (tempo manual, "Parameter file"; PINT's reader follows it): a line whose
first non-blank text is '#', or whose first token is the single letter 'C', is a comment; any
other line with a token is a field line. The expectation is the literal list of field lines of
the text below (line number, key), written by hand.
"""

from ephemeris.par_keys import survey

TEXT = """\
# a comment
PSRJ J0437-4715
C a TEMPO comment line
C
   # an indented comment
F0 173.6879458121843  # a trailing comment is not a comment line
CLK TT(BIPM2019)

F1 -1.728e-15
"""


def test_survey_lists_the_field_lines_and_no_comment():
    rows = survey(TEXT)
    assert [(line, key) for line, key, _, _ in rows] == [
        (2, "PSR"), (6, "F0"), (7, "CLK"), (9, "F1")]      # PSRJ is an alias of PSR
    assert all(cls != "refused" for _, _, cls, _ in rows), rows
