"""GET /api/compare as a table: one row per run (a DataFrame when pandas is installed)."""

from __future__ import annotations

from typing import Any, Dict, List, Optional

from .series import have_pandas


def _number(value: Any) -> float:
    if value is None:
        return float("nan")
    if isinstance(value, str):  # the server writes non-finite numbers as "NaN" / "Infinity"
        return float({"NaN": "nan", "Infinity": "inf", "-Infinity": "-inf"}.get(value, "nan"))
    return float(value)


def comparison_table(runs: List[Dict[str, Any]], parameters: List[Dict[str, Any]], metrics: List[Dict[str, Any]],
                     as_frame: Optional[bool] = None):
    """Columns id, name, status, seed, then each differing parameter and each metric, named by
    its JSON pointer ("/controller/params/k1", "/errors/position_error/itae"); metric cells
    are floats (NaN for none). ``as_frame`` None: a DataFrame when pandas is importable."""
    columns: Dict[str, List[Any]] = {
        "id": [r["id"] for r in runs],
        "name": [r.get("name") for r in runs],
        "status": [r.get("status") for r in runs],
        "seed": [r.get("seed") for r in runs],
    }
    for parameter in parameters:
        if parameter.get("differs"):
            columns[parameter["pointer"]] = list(parameter["values"])
    for metric in metrics:
        columns[metric["pointer"]] = [_number(v) for v in metric["values"]]
    if as_frame is None:
        as_frame = have_pandas()
    if not as_frame:
        return columns
    import pandas

    return pandas.DataFrame(columns).set_index("id")
