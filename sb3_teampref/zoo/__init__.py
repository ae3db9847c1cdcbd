"""RL Baselines3 Zoo integration: ``sb3-teampref train / enjoy / record_video / plots``.

Importing this package does not import rl_zoo3 (which patches Gymnasium and NumPy on import);
:mod:`sb3_teampref.zoo.cli` does, when a script runs.
"""

from sb3_teampref.zoo.config import PROFILES, ZOO_KEYS, ZooConfigError, check_entry, validate_zoo_config, zoo_config_path

__all__ = ["PROFILES", "ZOO_KEYS", "ZooConfigError", "check_entry", "validate_zoo_config", "zoo_config_path"]
