"""The MLflow runner user: the least-privileged account every client, the Prefect worker and
every Dask worker's task use, made by ``stack up`` through MLflow's user API with the admin's
credentials (which no client is given).

MLflow's basic auth lets any user create experiments and registered models and gives their
creator MANAGE on them (runs, versions, aliases, deleting its own archive versions); the
stack's ``default_permission`` is READ, so the runner can write nothing it did not create and
cannot create, promote or change users or permissions. Experiments and models an earlier
version of the stack made under the admin account are granted to the runner (MANAGE) once,
when the runner is made, so that an upgraded stack's runs go on writing to them.
"""

from __future__ import annotations

import base64
import json
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from typing import Any


class UserApiError(RuntimeError):
    """MLflow's user API refused a request (one line: the path, status and message)."""


class UserApi:
    """MLflow's REST API at ``url`` as ``username`` (basic auth)."""

    def __init__(self, url: str, username: str, password: str) -> None:
        self.url = url.rstrip("/")
        token = base64.b64encode(f"{username}:{password}".encode()).decode()
        self._authorization = f"Basic {token}"

    def call(self, method: str, path: str, body: dict[str, Any] | None = None) -> dict[str, Any]:
        """The JSON answer of ``method path``; `UserApiError` on an HTTP error."""
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(f"{self.url}{path}", data=data, method=method)
        request.add_header("Authorization", self._authorization)
        request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=60) as response:
                text = response.read().decode()
        except urllib.error.HTTPError as error:
            detail = error.read().decode(errors="replace")[:300]
            raise UserApiError(f"{method} {path}: HTTP {error.code}: {detail}") from None
        return json.loads(text) if text.strip() else {}

    def has_user(self, username: str) -> bool:
        query = urllib.parse.urlencode({"username": username})
        try:
            self.call("GET", f"/api/2.0/mlflow/users/get?{query}")
        except UserApiError as error:
            if "HTTP 404" in str(error):
                return False
            raise
        return True

    def pages(self, path: str, key: str) -> Iterator[dict[str, Any]]:
        """Every ``key`` item of a paged search (``GET path``)."""
        token = ""
        while True:
            page = {"max_results": 1000, **({"page_token": token} if token else {})}
            query = urllib.parse.urlencode(page)
            answer = self.call("GET", f"{path}?{query}")
            yield from answer.get(key, [])
            token = answer.get("next_page_token", "")
            if not token:
                return


def ensure_runner(api: UserApi, username: str, password: str) -> bool:
    """Make the runner user with ``password`` if MLflow has none of that name, granting it
    what already exists (see the module docstring), or set its password to ``password``.
    Whether it was made now. ``api`` speaks as the admin."""
    if api.has_user(username):
        api.call(
            "PATCH", "/api/2.0/mlflow/users/update-password",
            {"username": username, "password": password},
        )  # fmt: skip
        return False
    api.call("POST", "/api/2.0/mlflow/users/create", {"username": username, "password": password})
    for experiment in api.pages("/api/2.0/mlflow/experiments/search", "experiments"):
        if experiment["experiment_id"] != "0":  # MLflow's Default: no run of the project's
            _grant(api, username, "experiment", experiment["experiment_id"])
    for model in api.pages("/api/2.0/mlflow/registered-models/search", "registered_models"):
        _grant(api, username, "registered_model", model["name"])
    return True


def _grant(api: UserApi, username: str, kind: str, resource: str) -> None:
    api.call(
        "POST", "/api/3.0/mlflow/users/permissions/grant",
        {"username": username, "resource_type": kind, "resource_id": resource,
         "permission": "MANAGE"},
    )  # fmt: skip


def wait_until_up(url: str, seconds: float) -> None:
    """Return once ``url``/health answers 200; `UserApiError` after ``seconds``."""
    deadline = time.monotonic() + seconds
    while True:
        try:
            with urllib.request.urlopen(f"{url.rstrip('/')}/health", timeout=5) as response:
                if response.status == 200:
                    return
        except (urllib.error.URLError, OSError):
            pass
        if time.monotonic() > deadline:
            raise UserApiError(f"mlflow: {url} did not answer within {seconds:.0f} s")
        time.sleep(1)
