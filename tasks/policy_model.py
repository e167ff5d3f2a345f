"""MLflow pyfunc model of a trained policy, logged as "models from code".

``mlflow.pyfunc.load_model(uri).predict(obs_batch)`` returns the deterministic actions of the
policy for an ``(n, obs_dim)`` float32 batch. The policy zip travels as the ``policy``
artifact; ``model_config["backend"]`` (``sb3`` or ``sbx``; models logged before it existed:
``sb3``) and ``model_config["algorithm"]`` say which class reads it. This file imports only
MLflow, NumPy and SB3 or SBX (not this project), so the logged model serves wherever its
pip requirements are installed.
"""

from __future__ import annotations

from typing import Any

import mlflow
import numpy as np
from mlflow.pyfunc import PythonModel, PythonModelContext


class PolicyModel(PythonModel):
    """Observations in, deterministic actions out."""

    def load_context(self, context: PythonModelContext) -> None:
        config = context.model_config or {}
        # here: the served model imports only the library of the backend it was trained on
        if config.get("backend", "sb3") == "sbx":
            from sbx import SAC, TD3
        else:
            from stable_baselines3 import SAC, TD3
        cls = {"sac": SAC, "td3": TD3}[config.get("algorithm", "sac")]
        self.model = cls.load(context.artifacts["policy"], device="cpu")

    # MLflow 3 would derive a schema from predict's type hints (accepting only list[...] inputs,
    # rejecting arrays); the logged tensor signature validates the input instead.
    _skip_type_hint_validation = True

    def predict(
        self, context: PythonModelContext, model_input: np.ndarray, params: Any = None
    ) -> np.ndarray:
        observations = np.asarray(model_input, dtype=np.float32)
        actions, _ = self.model.predict(observations, deterministic=True)
        return np.asarray(actions, dtype=np.float32)


mlflow.models.set_model(PolicyModel())
