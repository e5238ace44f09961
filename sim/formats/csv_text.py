"""CSV text of columns of str fields: the bytes `csv.writer(lineterminator="\\n")` writes, joined
directly when no field needs quoting (a timeline's ~400,000 numbers: 4x faster than the writer,
which inspects every field for the characters that need quotes)."""

from __future__ import annotations

import csv
import io
import re

# what makes csv.writer (QUOTE_MINIMAL) quote a field
_NEEDS_QUOTES = re.compile(r'[,"\r\n]')


def csv_text(header, columns, unquoted=()) -> str:
    """The CSV text of `header` and the rows of `columns` (lists of str of equal length, one per
    column). `unquoted`: indices of the columns that cannot hold a comma, quote or line break
    (numbers' text), which are not searched; when any other field (or the header) holds one,
    or a row has a single empty field (the writer quotes it), csv.writer writes it all."""
    searched = [header] + [c for j, c in enumerate(columns) if j not in set(unquoted)]
    single_empty = len(columns) == 1 and "" in columns[0]
    if single_empty or any(_NEEDS_QUOTES.search("\0".join(c)) for c in searched):
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        w.writerows(zip(*columns))
        return buf.getvalue()
    rows = "\n".join(map(",".join, zip(*columns)))
    return ",".join(header) + "\n" + (rows + "\n" if rows else "")
