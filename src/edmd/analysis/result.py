"""The common shape of analysis results: values, their uncertainties, and a plot."""

from __future__ import annotations

import dataclasses
import json

import numpy as np


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return _jsonable(x.to_dict()) if hasattr(x, "to_dict") else _jsonable(dataclasses.asdict(x))
    return x


@dataclasses.dataclass
class Result:
    """Base class of every analysis result (a dataclass).

    Subclasses hold values with their standard errors as fields named ``x`` and ``x_err``, and
    implement :meth:`plot`. :meth:`to_dict` gives a JSON-able summary (arrays as lists).
    """

    def to_dict(self) -> dict:
        return {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def to_json(self) -> str:
        return json.dumps(self.to_dict())

    def plot(self, ax=None):  # pragma: no cover - abstract
        """Draw the result on ``ax`` (a new figure if None) and return the axes."""
        raise NotImplementedError

    @staticmethod
    def _axes(ax):
        if ax is None:
            import matplotlib.pyplot as plt

            _, ax = plt.subplots(figsize=(5, 3.6), constrained_layout=True)
        return ax
