"""Training of the Dubins path-following NN controllers with CMA-ES (paper §4.2).

``cma`` is optional: importing this package never imports it; only
:func:`train_controller` does.
"""

from symbarrier.train.cmaes import (
    TrainConfig,
    TrainingHistory,
    TrainResult,
    save_history_json,
    save_model_yaml,
    save_network_yaml,
    train_controller,
)
from symbarrier.train.dubins import DEFAULT_PATH, DEFAULT_STARTS

__all__ = [
    "DEFAULT_PATH",
    "DEFAULT_STARTS",
    "TrainConfig",
    "TrainingHistory",
    "TrainResult",
    "save_history_json",
    "save_model_yaml",
    "save_network_yaml",
    "train_controller",
]
