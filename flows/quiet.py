"""Keep a normal run's console free of telemetry, banners and shutdown noise, and its start
patient on a busy machine.

Prefect's ephemeral server sends a telemetry heartbeat (which can log a "database is locked"
traceback on SQLite) and announces itself with a multi-line banner; its events worker warns
while it drains at exit. None of that is the user's
business in a normal run. Exported environment variables still take precedence. A task or flow
that failed because a server stayed away (a refused connection, a 503) is logged in one line,
without the traceback of the HTTP client's internals (`_OutageInOneLine`); the CLI then says
how to resume (docs/faults.md).
"""

from __future__ import annotations

import logging
import os
import warnings

_DEFAULTS = {
    "PREFECT_SERVER_ANALYTICS_ENABLED": "false",
    "PREFECT_SERVER_LOGGING_LEVEL": "WARNING",
    "PREFECT_LOGGING_LOG_PRINTS": "false",
    # pygame renders rgb_array frames without a display; SDL would still look for one and
    # print "XDG_RUNTIME_DIR is invalid" on headless machines
    "SDL_VIDEODRIVER": "dummy",
    "SDL_AUDIODRIVER": "dummy",
    # with a tracking server, MLflow prints two "View run/experiment at" lines per run it ends;
    # the run's own summary already names the MLflow run
    "MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT": "true",
    # the ephemeral server starts in ~5 s on an idle machine, but past Prefect's default 20 s
    # when both cores are busy training (seen here): a run would die before its first epoch
    "PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS": "120",
}
_BANNERS = ("Starting temporary server", "Stopping temporary server")


class _DropBanners(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(_BANNERS)


def _is_outage(error: BaseException | None) -> bool:
    """A refused or failed connection (an OSError, as requests' and the socket's are) somewhere
    in the exception's chain, or a server answering 503."""
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        if isinstance(error, OSError) or "error code 503" in str(error):
            return True
        error = error.__cause__ or error.__context__
    return False


class _OutageInOneLine(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and _is_outage(record.exc_info[1]):
            record.exc_info = None
            record.exc_text = None
        return True


def apply_defaults() -> None:
    for key, value in _DEFAULTS.items():
        os.environ.setdefault(key, value)
    logging.getLogger("prefect").addFilter(_DropBanners())
    for runs in ("prefect.task_runs", "prefect.flow_runs"):
        logging.getLogger(runs).addFilter(_OutageInOneLine())
    logging.getLogger("EventsWorker").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore", message=".*pkg_resources is deprecated.*")
