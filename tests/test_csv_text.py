"""`sim.formats.csv_text` writes the bytes csv.writer writes, quoting or not."""

import csv
import io

import pytest

from sim.formats.csv_text import csv_text


def _writer_text(header, columns):
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(zip(*columns))
    return buf.getvalue()


@pytest.mark.parametrize("columns", [
    [["1", "2"], ["0.5", "nan"], ["", "PSR B1937+21"]],
    [["1", "2"], ["a,b", 'say "x"'], ["line\nbreak", "cr\r"]],
    [["", "x"]],
    [[], []],
])
def test_same_bytes_as_csv_writer(columns):
    header = [f"c{j}" for j in range(len(columns))]
    assert csv_text(header, columns, unquoted=[0]) == _writer_text(header, columns)
    assert csv_text(header, columns) == _writer_text(header, columns)
