"""System identification workflows: ``python -m sysid params|record|fit|validate``.

One readable file per command; the reusable parts live in :mod:`irss_mj.params`,
:mod:`irss_mj.recording` and :mod:`irss_mj.identification`.  See docs/sysid.md.
"""
