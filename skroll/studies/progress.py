"""A sweep's table as its points finish: the rows in point order, ``sweep.csv`` rewritten after each,
and one progress line per point (done, failed, remaining, elapsed, ETA)."""

import time

from .points import write_csv


class _Progress:
    def __init__(self, total, stream):
        self.total, self.stream = total, stream
        self.done = self.failed = self.solved = 0
        self.start = time.perf_counter()

    def update(self, row, name):
        self.done += row["status"] == "ok"
        self.failed += row["status"] != "ok"
        self.solved += row["solved"]
        finished = self.done + self.failed
        remaining = self.total - finished
        elapsed = time.perf_counter() - self.start
        if remaining == 0:
            eta = "0s"
        elif self.solved:
            eta = f"{elapsed / self.solved * remaining:.0f}s"
        else:
            eta = "?"
        what = "reused" if not row["solved"] else row["status"]
        if self.stream is not None:
            print(
                f"[sweep] {finished}/{self.total} {name}: {what} | done {self.done}, failed {self.failed}, "
                f"remaining {remaining} | elapsed {elapsed:.0f}s, ETA {eta}",
                file=self.stream,
                flush=True,
            )


class _Rows:
    """The rows of the sweep's points, in point order, filled in as the points finish (with a progress line)."""

    def __init__(self, points, names, scenes, labels, tracker, csv_path=None):
        self.points, self.names, self.scenes, self.labels = points, names, scenes, labels
        self.tracker = tracker
        self.rows = [None] * len(points)
        self.csv_path = csv_path
        self.live = False  # rewrite sweep.csv after every finished point (after the reused ones)

    def write_csv(self):
        """sweep.csv of the points finished so far (atomically: always a whole table)."""
        if self.csv_path is not None:
            write_csv(self.rows, self.names, self.csv_path)

    def finish(self, i, row):
        """Record point i's row (reused, solved or lost): its varied values, name and resolved scene around it."""
        row = {
            **{n: self.points[i].get(n) for n in self.names},
            "point": self.labels[i],
            **row,
            "scene": self.scenes[i],
        }
        self.rows[i] = row
        if self.live:
            self.write_csv()
        self.tracker.update(row, self.labels[i])
