"""Behaviour unchanged: the records of fixed episodes equal the golden copy byte for byte.

See tests/golden_records.py for what the episodes are and how to regenerate the copy (only
in a commit that changes behaviour on purpose, and says so).
"""

from __future__ import annotations

import json

import pytest
from golden_records import GOLDEN, lines


@pytest.mark.slow
def test_records_equal_the_golden_copy():
    want = GOLDEN.read_text().splitlines()
    got = lines()
    assert len(got) == len(want) == 20
    for g, w in zip(got, want):
        if g != w:
            gd, wd = json.loads(g), json.loads(w)
            diff = {k: (wd.get(k), gd.get(k)) for k in sorted(set(gd) | set(wd)) if gd.get(k) != wd.get(k)}
            pytest.fail(f"{wd['tree']} {wd['episode_id']}: fields differ (golden, now): {diff}")
