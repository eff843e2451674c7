"""Numeric tables as text, formatted a block of rows at a time (one printf-style ``%`` per block, in C)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Rows formatted by one ``%`` operation.
BLOCK_ROWS = 512


def format_rows(values: np.ndarray, cell_formats: Sequence[str], separator: str) -> str:
    """The rows of a numeric table as text, every row ending with a line break.

    Args:
        values: (F, N) numbers (float64 or integers); NaN cells are written blank.
        cell_formats: N printf-style formats, one per column (``"%.6f"``, ``"%d"``, ...); ``%`` formats a
            Python float exactly as ``format(value, ".6f")`` does, so the text equals cell-by-cell
            formatting. A ``"%d"`` column must hold no NaN.
        separator: between the cells of a row.

    Returns:
        ``"".join(separator.join(cells) + "\\n" for each row)``.
    """
    table = np.asarray(values, dtype=np.float64)
    if table.ndim != 2 or table.shape[1] != len(cell_formats):
        raise ValueError(f"values must be (F, {len(cell_formats)}), got {table.shape}")
    row = separator.join(cell_formats) + "\n"
    blocks = []
    for start in range(0, table.shape[0], BLOCK_ROWS):
        block = table[start:start + BLOCK_ROWS]
        # "nan" appears in formatted numbers only as a whole NaN cell
        blocks.append(((row * block.shape[0]) % tuple(block.ravel().tolist())).replace("nan", ""))
    return "".join(blocks)
