"""The end of the wear of a layer: the wear curve stops where the worn depth reaches the layer's thickness
(the front meets the rigid base) with a ``"worn_through"`` event."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from wear.kinetics import WearResult


def end_at_depth(result: WearResult, depth: float) -> WearResult:
    """``result`` cut where its wear ``h`` first reaches ``depth`` (length): the curve up to that point
    (linear within a segment of surface wear; at a delamination whose jump passes ``depth``, the jump's
    path), the events before it, and ``{"kind": "worn_through", "path", "depth"}``; the late rate is then
    undefined (NaN: no steady state once the layer is gone). Unchanged if ``h`` stays below ``depth``."""
    if not (math.isfinite(depth) and depth > 0.0):
        raise ValueError(f"depth = {depth!r}: must be finite and > 0 (length)")
    h, s = np.asarray(result.wear, float), np.asarray(result.path, float)
    over = np.flatnonzero(h >= depth)
    if over.size == 0:
        return result
    k = int(over[0])
    if k == 0:
        s_end = float(s[0])
    elif s[k] == s[k - 1]:  # a jump (delamination) through the base
        s_end = float(s[k])
    else:
        s_end = float(s[k - 1] + (depth - h[k - 1]) * (s[k] - s[k - 1]) / (h[k] - h[k - 1]))
    path = np.append(s[:k], s_end)
    wear = np.append(h[:k], depth)
    events = [e for e in result.events if e["path"] < s_end or (e["path"] == s_end and e["depth"] < depth)]
    events.append({"kind": "worn_through", "path": s_end, "depth": float(depth)})
    incubation = result.incubation_path if result.incubation_path <= s_end else s_end
    return dataclasses.replace(result, path=path, wear=wear, events=events, steady_rate=math.nan,
                               incubation_path=incubation)
