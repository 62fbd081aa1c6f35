"""The progress line's estimate of the time left, with finished runs faked as records."""

import io
import types

from yadecal.sim.progress import Progress


def record(seconds, reused=False):
    return types.SimpleNamespace(reused=reused, ok=True, result={"wall_time_s": seconds})


def test_time_left_divides_by_the_pools_width_not_the_running_count_at_a_finish():
    # two slots busy; when the first finishes its successor has not started yet, so only
    # one test runs at that instant: 8 tests of 60 s left on 2 slots are 4 minutes, not 8
    progress = Progress(10, stream=io.StringIO())
    progress.started()
    progress.started()
    progress.finished(record(60.0))
    progress.finished(record(60.0))
    assert progress.running == 0
    assert progress.eta() == 8 * 60.0 / 2
    assert "about 0:04:00 left" in progress.stream.getvalue().splitlines()[-1]


def test_time_left_uses_no_more_slots_than_tests_remain():
    progress = Progress(3, stream=io.StringIO())
    for _ in range(3):
        progress.started()
    progress.finished(record(30.0))
    progress.finished(record(30.0))
    assert progress.eta() == 30.0  # the last test runs alone


def test_reused_tests_add_no_time_and_no_estimate_without_a_run():
    progress = Progress(4, stream=io.StringIO())
    progress.finished(record(0.0, reused=True))
    assert progress.eta() is None and progress.reused == 1
