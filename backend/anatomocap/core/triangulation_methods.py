"""The triangulation methods' names and the default, importable without numpy (the command line's options
read them before any computation)."""

from __future__ import annotations

#: ``strategic``: the paper's strategic triangulation (§III-D; ALGORITHMS.md §3); ``weighted``: eq. 2 with every
#: camera; ``temporal``: strategic, then gated re-triangulation and a robust smoother (docs/temporal-model.md).
METHODS = ("strategic", "weighted", "temporal")

#: The method every entry point (``process`` requests, the command line, the pipeline) uses when none is named:
#: the temporal model, with a lower mean and p95 error and a higher AUC than the paper's ``strategic`` method at
#: the same coverage on every scene of the temporal benchmark (``docs/benchmarks.md``, section "Temporal model
#: vs paper-strategic"; docs/temporal-model.md "Default"). ``strategic`` stays available by name.
DEFAULT_METHOD = "temporal"
