"""``bench.mutation`` refuses an unknown commit in one line (issue 19), before copying anything."""

from __future__ import annotations

import os

import pytest

from bench import mutation


def test_an_unknown_rev_is_one_line_on_stderr_and_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: os.PathLike[str]
) -> None:
    rc = mutation.main(["costs", "--rev", "no-such-commit-0000", "--workdir", str(tmp_path)])
    out, err = capsys.readouterr()
    assert rc == 2
    assert out == ""
    assert err == "python -m bench.mutation: error: not a commit: no-such-commit-0000\n"


def test_the_mutation_profile_is_registered_without_shrinking() -> None:
    from hypothesis import Phase, settings

    prof = settings.get_profile("mutation")
    assert Phase.shrink not in prof.phases
    assert prof.derandomize and prof.database is None and prof.deadline is None
    assert prof.max_examples == 25
