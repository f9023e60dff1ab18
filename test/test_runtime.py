"""nodes/runtime: what running a node needs that is not the graph (the log summary)."""

import time

from passive_compensation_ros.nodes.runtime import LogSummary


class _Logger:

    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(('error', text))

    def warning(self, text):
        self.lines.append(('warning', text))


def test_a_flood_of_one_event_is_one_line_a_period_that_counts_the_rest():
    log = _Logger()
    summary = LogSummary(log, period=0.2)
    t0 = time.perf_counter()
    for _ in range(10_000):
        summary('error', 'refused', 'refused: junk')
    per_event = (time.perf_counter() - t0) / 10_000
    summary('warning', 'foreign', 'ignored: foreign')  # another kind has its own period
    assert log.lines == [('error', 'refused: junk'), ('warning', 'ignored: foreign')]
    time.sleep(0.25)
    summary('error', 'refused', 'refused: junk')
    assert log.lines[-1] == ('error', 'refused: junk (9999 more like it in the last 0.2 s)')
    # Microseconds, not rclpy's throttled logger's ~0.6 ms a call (a bound a loaded machine keeps:
    # ~1 us measured).
    assert per_event < 50e-6, per_event


def test_one_summary_logs_several_severities_through_rclpys_logger():
    # rclpy keys a logger's state by the calling line: one line that logged an error and then a
    # warning raised 'Logger severity cannot be changed between calls' inside robot_sim's loop.
    from rclpy.logging import get_logger

    summary = LogSummary(get_logger('test_log_summary'), period=0.0)
    for level in ('error', 'warning', 'info', 'error', 'warning'):
        summary(level, level, f'a line at {level}')
