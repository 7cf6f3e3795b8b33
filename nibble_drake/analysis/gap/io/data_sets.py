"""One directory, one data set: the check the run readers make on a directory's runs.

A data set is the runs of one test campaign or of one synthetic truth; runs may name theirs
in the ``data_set`` metadata key (docs/measured-data.md), and ``synth-measured`` writes one
id per data set. Runs of two data sets in one directory would be diagnosed as one vehicle.
"""

import json
from pathlib import Path

from nibble_drake.analysis.gap.io.channels import RunFileError

__all__ = ["check_one_data_set"]


def check_one_data_set(directory, runs):
    """A directory's runs must be of one data set: refuse a directory whose runs carry
    different ``data_set`` values (or some carry one and others none), naming two files.
    Runs of several data sets given as separate paths are the user's choice."""
    by_set = {}
    for r in runs:
        by_set.setdefault(r.data_set, r)
    if len(by_set) > 1:
        (a, ra), (b, rb) = sorted(by_set.items(), key=lambda kv: str(kv[1].source))[:2]
        raise RunFileError(
            f"{directory}: holds runs of more than one data set "
            f"({Path(ra.source).with_suffix('.json').name}: data_set {json.dumps(a)}, "
            f"{Path(rb.source).with_suffix('.json').name}: data_set {json.dumps(b)}); "
            "put each data set in its own directory, or give the runs as files")
