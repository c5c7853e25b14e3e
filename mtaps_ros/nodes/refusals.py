"""What a node refuses, counted by kind and logged at most once a second per kind, naming the offending
field: a flood of bad messages costs a counter increment each, not a log line each."""
import time
from collections import Counter

LOG_PERIOD_S = 1.0


class Refusals:
    def __init__(self, logger, period_s=LOG_PERIOD_S):
        self.logger, self.period_s = logger, period_s
        self.counts = Counter()          # kind -> messages refused
        self.last_logged = {}            # kind -> monotonic time of its last log line
        self.unlogged = Counter()        # kind -> refused since that line

    def refuse(self, kind, why):
        """Count one refused message of `kind` ("feedback", "transitions", "actions", "events") and log `why`
        (a str, or a callable making it, so that a flood does not even format its reasons)."""
        self.counts[kind] += 1
        self.warn(kind, why, prefix=f"refused a {kind.rstrip('s')} message: ")

    def warn(self, key, why, prefix=""):
        """A rate-limited warning: the first of `key` in each period is logged, the rest are summed into it."""
        now = time.monotonic()
        if now - self.last_logged.get(key, -self.period_s) < self.period_s:
            self.unlogged[key] += 1
            return
        more = f" (and {self.unlogged[key]} more like it in the last {now - self.last_logged[key]:.1f} s)" \
            if self.unlogged[key] else ""
        self.logger.warning(prefix + (why() if callable(why) else why) + more)
        self.last_logged[key], self.unlogged[key] = now, 0
