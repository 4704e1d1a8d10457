"""System identification workflows: ``python -m sysid params|record|fit|validate``.

One readable file per command; the reusable parts live in :mod:`irss_mj.params` and
:mod:`irss_mj.identification` (the recording format in
:mod:`irss_mj.identification.recording`).  See docs/sysid.md.
"""
