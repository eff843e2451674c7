"""The page's words for the subject's measurements (``frontend/src/api/fieldMessages.ts``: "Height is in metres:
between 0.3 and 3 m") give the ranges the API's schema checks: the schema is the one place they are set, and
this test fails when either side changes alone."""

from __future__ import annotations

import datetime as dt
import re
from pathlib import Path

import pytest
from pydantic import ValidationError

from anatomocap.api.schemas.subjects import SubjectCreate, SubjectUpdate

FIELD_MESSAGES = Path(__file__).resolve().parents[2] / "frontend" / "src" / "api" / "fieldMessages.ts"
#: One entry of the page's ``FIELDS``: ``height_m: { name: …, range: [0.3, 3] },``.
RANGE = re.compile(r"^\s*(\w+): \{[^\n]*\brange: \[([^,\]]+), ([^\]]+)\]", re.MULTILINE)


def _page_ranges() -> dict[str, tuple[str, str]]:
    return {field: (low.strip(), high.strip()) for field, low, high in RANGE.findall(FIELD_MESSAGES.read_text())}


def _schema_bounds(model: type, field: str) -> tuple[float, float]:
    """A nullable number's bounds in the model's JSON schema (what the OpenAPI document and the client get)."""
    number = next(option for option in model.model_json_schema()["properties"][field]["anyOf"]
                  if option["type"] != "null")
    return (number.get("exclusiveMinimum", number.get("minimum")),
            number.get("exclusiveMaximum", number.get("maximum")))


@pytest.mark.parametrize("model", [SubjectCreate, SubjectUpdate])
def test_the_pages_ranges_are_the_api_schemas(model):
    page = _page_ranges()
    assert set(page) == {"height_m", "mass_kg", "birth_year"}
    for field in ("height_m", "mass_kg"):
        assert tuple(float(bound) for bound in page[field]) == _schema_bounds(model, field), field
    # Birth years: from the schema's minimum to this year (the API refuses a year in the future).
    low, high = page["birth_year"]
    assert float(low) == _schema_bounds(model, "birth_year")[0]
    assert high == "new Date().getFullYear()"
    this_year = dt.date.today().year
    assert model(code="S01", birth_year=this_year).birth_year == this_year
    with pytest.raises(ValidationError, match="birth_year"):
        model(code="S01", birth_year=this_year + 1)
