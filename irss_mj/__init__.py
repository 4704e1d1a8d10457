"""irss-mj: an interactive robot soccer system (MiroSot 3 vs 3) in MuJoCo and dm_control."""

__version__ = "0.1.0"
