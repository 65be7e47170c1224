"""The Gymnasium face of the benchmark: ``fuzzy_foaic/Polishing-v0`` (:class:`PolishingEnv`).

Importing this module registers the environment (Gymnasium 1.x loads no plug-in
entry points, so something must import it)::

    import gymnasium
    import fuzzy_foaic.gym  # registers fuzzy_foaic/Polishing-v0

    env = gymnasium.make("fuzzy_foaic/Polishing-v0", scenario="puma560-sine", action_mode="residual")

or, without the import, ``gymnasium.make("fuzzy_foaic.gym:fuzzy_foaic/Polishing-v0", ...)``.
Many worlds in lockstep (:class:`PolishingVectorEnv`, the batched engine)::

    envs = gymnasium.make_vec("fuzzy_foaic/Polishing-v0", num_envs=64, vectorization_mode="vector_entry_point")

(Gymnasium imports the module named before the colon). See ``docs/gym.md``.
"""

from gymnasium.envs.registration import register, registry

from .env import PolishingEnv, RewardParams
from .vector_env import PolishingVectorEnv

ENV_ID = "fuzzy_foaic/Polishing-v0"

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="fuzzy_foaic.gym.env:PolishingEnv",
        vector_entry_point="fuzzy_foaic.gym.vector_env:PolishingVectorEnv",
        disable_env_checker=False,
    )

__all__ = ["ENV_ID", "PolishingEnv", "PolishingVectorEnv", "RewardParams"]
