"""Reproduce Figures 1–5 of the original study (see edmd.demo.study for the choices made).

Usage:  python examples/study_figures.py [output_directory]      (default ./study-figures)
"""

import json
import os
import sys

import matplotlib

matplotlib.use("Agg")

from edmd.demo.study import study_figures  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "study-figures"
summary = study_figures(out)
for key in ("figure1", "figure2", "figure3", "figure4"):
    print(key, json.dumps(summary[key], default=float))
print(f"figures written to {os.path.abspath(out)}")
