"""Recorded samples: the f64 form of GET /api/runs/{id}/series as numpy arrays.

The body is raw little-endian doubles, channel after channel (``rows`` values each), named by
the ``X-Wmrlab-Channels`` header and sized by ``X-Wmrlab-Rows``: every value comes back bit for
bit (NaN and infinities included) and nothing is parsed as text.
"""

from __future__ import annotations

from typing import Dict, List, Mapping

import numpy as np


def decode_f64(headers: Mapping[str, str], body: bytes) -> Dict[str, np.ndarray]:
    """{channel: float64 array} from a format=f64 answer (headers with lower-case names)."""
    channels: List[str] = [c for c in headers.get("x-wmrlab-channels", "").split(",") if c]
    rows = int(headers.get("x-wmrlab-rows", "0"))
    expected = len(channels) * rows * 8
    if len(body) != expected:
        raise ValueError(f"f64 series: {len(body)} bytes for {len(channels)} channels x {rows} rows "
                         f"(expected {expected})")
    # bytearray: the arrays are writable and share one block (no copy per channel).
    values = np.frombuffer(bytearray(body), dtype="<f8").reshape(len(channels), rows) if channels else None
    return {name: values[i] for i, name in enumerate(channels)} if values is not None else {}


def have_pandas() -> bool:
    try:
        import pandas  # noqa: F401
    except ImportError:
        return False
    return True


def as_frame(columns: Mapping[str, np.ndarray]):
    """A pandas DataFrame of the columns (ImportError naming pandas when it is not installed)."""
    try:
        import pandas
    except ImportError as error:
        raise ImportError("as_frame=True needs pandas (pip install pandas, or apt install python3-pandas); "
                          "without it, series() returns a dict of numpy arrays") from error
    return pandas.DataFrame(dict(columns))
