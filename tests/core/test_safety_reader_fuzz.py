"""Readers that cannot be broken: seeded mutation campaigns over geometry and calibration TOML,
settings (with HSV profiles) and the window layout. Only the reader's own error type may come
out (start-up itself never raises), no read takes over 2 s, memory stays bounded.

A few hundred files each by default; 8,000 each under the ``slow`` mark (the issue's target).
The same campaigns print their counts with ``python -m tests.core.fuzz_support 8000``.
"""

from __future__ import annotations

import pytest

from tests.core.fuzz_support import campaigns


def test_every_reader_survives_a_short_campaign(tmp_path):
    for campaign in campaigns(tmp_path, count=150, seed=11, trace_every=3):
        campaign.check()
        assert campaign.accepted + campaign.refused == campaign.files == 150


@pytest.mark.slow
def test_every_reader_survives_8000_mutated_files(tmp_path):
    results = campaigns(tmp_path, count=8000, seed=0, trace_every=10)
    print()
    for campaign in results:
        print(campaign.line())
    for campaign in results:
        campaign.check()
        # The campaign is not all rejects: a good share of the mutants still read.
        assert campaign.accepted > 0
