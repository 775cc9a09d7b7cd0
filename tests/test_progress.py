"""The commands' one progress display: tqdm on a terminal, plain lines in a log."""

import io

from quadcrawl.cli.progress import Progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_a_line_per_tenth_and_the_end():
    log = io.StringIO()
    bar = Progress("fpfc", 100, "%", log)
    for k in range(1001):
        bar.fraction(k / 1000)
    bar.close()
    lines = log.getvalue().splitlines()
    assert lines == [f"fpfc: {p} %" for p in range(0, 101, 10)]
    assert "\r" not in log.getvalue()


def test_a_timed_log_says_the_count_and_the_detail():
    log = io.StringIO()
    bar = Progress("sweep", 12, "runs", log, every_s=3600.0)
    bar.update(0, "0 fell")
    bar.update(5, "1 fell")  # not yet due
    bar.message("sweep: run abc failed")
    bar.update(12, "1 fell", log_detail=" (1 fell), 9.0 runs/min")
    assert log.getvalue().splitlines() == [
        "sweep: 0/12 runs (0 fell)", "sweep: run abc failed", "sweep: 12/12 runs (1 fell), "
        "9.0 runs/min"]


def test_a_terminal_gets_a_tqdm_bar():
    screen = _Terminal()
    bar = Progress("sweep", 4, "runs", screen, every_s=5.0)
    bar.update(1, "0 fell")
    bar.message("sweep: run abc failed")
    bar.update(4, "1 fell")
    bar.close()
    text = screen.getvalue()
    assert "\r" in text and "4/4" in text and "1 fell" in text
    assert "sweep: run abc failed\n" in text
