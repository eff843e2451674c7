"""Which markers of a file were detected and which augmented, and by which model, in every marker format.

``metadata["marker_sources"]`` of a ``Trajectories`` (``core.augmentation.marker_sources``) is written as:
- TRC: two more fields on the first line (after the file name and ``SIMULATED``, which TRC readers such as
  OpenSim ignore): ``AUGMENTER=<name>@<sha256>`` and ``AUGMENTED=<marker>,<marker>,…``;
- C3D: parameters ``ANATOMOCAP:AUGMENTER`` (name), ``ANATOMOCAP:AUGMENTER_SHA256``, ``ANATOMOCAP:AUGMENTED``
  (labels);
- CSV: comment lines ``# augmenter: <name> sha256=<sha256>`` and ``# augmented: <marker>,…``.
Every marker not listed as augmented is detected. Reading gives the same ``marker_sources`` back.
"""

from __future__ import annotations

from collections.abc import Sequence

from anatomocap.core.augmentation import marker_sources


def augmented_fields(metadata: dict) -> tuple[str, str, list[str]] | None:
    """(model name, sha256, augmented marker names) of trajectories' metadata, or None when not augmented."""
    sources = metadata.get("marker_sources")
    if not sources:
        return None
    augmented = [name for name, source in sources["sources"].items() if source == "augmented"]
    return sources["augmenter"]["name"], sources["augmenter"]["sha256"], augmented


def sources_from_fields(name: str, sha256: str, augmented: Sequence[str], markers: Sequence[str]) -> dict:
    """``metadata["marker_sources"]`` rebuilt from what a file stores."""
    augmented_set = set(augmented)
    return marker_sources(name, sha256, {m: "augmented" if m in augmented_set else "detected" for m in markers})


def _text_lines(metadata: dict, augmenter: str, augmented: str) -> list[str]:
    """``augmenter`` (a template of ``name`` and ``sha256``) and ``augmented`` followed by the augmented markers,
    for the metadata (none when not augmented)."""
    fields = augmented_fields(metadata)
    if fields is None:
        return []
    name, sha256, markers = fields
    return [augmenter.format(name=name, sha256=sha256), augmented + ",".join(markers)]


def trc_fields(metadata: dict) -> list[str]:
    """The TRC first-line fields for the metadata (none when not augmented)."""
    return _text_lines(metadata, "AUGMENTER={name}@{sha256}", "AUGMENTED=")


def from_trc_fields(fields: Sequence[str], markers: Sequence[str]) -> dict | None:
    """``marker_sources`` from TRC first-line fields, or None when they hold none."""
    values = dict(f.strip().split("=", 1) for f in fields if f.strip().startswith(("AUGMENTER=", "AUGMENTED=")))
    if "AUGMENTER" not in values:
        return None
    name, _, sha256 = values["AUGMENTER"].partition("@")
    return sources_from_fields(name, sha256, [m for m in values.get("AUGMENTED", "").split(",") if m], markers)


def csv_comments(metadata: dict) -> list[str]:
    """The CSV comment lines for the metadata (none when not augmented)."""
    return _text_lines(metadata, "# augmenter: {name} sha256={sha256}", "# augmented: ")


def from_csv_comments(comments: Sequence[str], markers: Sequence[str]) -> dict | None:
    found = {line[2:].split(":", 1)[0]: line.split(":", 1)[1].strip() for line in comments
             if line.startswith(("# augmenter:", "# augmented:"))}
    if "augmenter" not in found:
        return None
    name, _, sha256 = found["augmenter"].partition(" sha256=")
    return sources_from_fields(name, sha256, [m for m in found.get("augmented", "").split(",") if m], markers)
