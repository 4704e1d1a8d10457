"""irss-mj: an interactive robot soccer system (MiroSot 3 vs 3) in MuJoCo and dm_control."""

import os

# Headless by default: dm_control picks its GL backend at import, and without a display
# GLFW only prints a warning. EGL (Mesa's software EGL here) renders offscreen.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"

#: Gymnasium ids -> task names (irss_mj.envs.gym_env); registered at import when the
#: optional extra is installed, so ``gymnasium.make("irss_mj/Match-v0")`` works.
GYM_IDS = {"irss_mj/Match-v0": "match", "irss_mj/Match2v2-v0": "match_2v2",
           "irss_mj/Case1-v0": "case1", "irss_mj/Case2-v0": "case2"}


def _register_gym_envs() -> None:
    try:
        import gymnasium
    except ImportError:
        return
    for env_id, task in GYM_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="irss_mj.envs:gym_env",
                               kwargs={"task": task})


_register_gym_envs()
