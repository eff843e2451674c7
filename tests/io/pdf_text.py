"""The text of a PDF as text search and extraction read it, for the report tests (no PDF library is
installed): each page's content stream (matplotlib writes one a page, in order) inflated, the strings its
``(…) Tj`` and ``[(…) …] TJ`` operators show, one a line."""

from __future__ import annotations

import re
import zlib


def page_texts(pdf: bytes) -> list[str]:
    """Per page, the shown strings (WinAnsi, the standard fonts' encoding), joined by newlines."""
    texts = []
    for stream in re.findall(rb"stream\r?\n(.*?)\r?\nendstream", pdf, re.S):
        try:
            content = zlib.decompress(stream)
        except zlib.error:
            continue
        shown = []
        for array, single in re.findall(rb"\[(.*?)\]\s*TJ|\(((?:\\.|[^\\)])*)\)\s*Tj", content, re.S):
            pieces = re.findall(rb"\(((?:\\.|[^\\)])*)\)", array) if array else [single]
            shown.append(b"".join(pieces).replace(b"\\(", b"(").replace(b"\\)", b")").decode("cp1252"))
        if shown:
            texts.append("\n".join(shown))
    return texts
