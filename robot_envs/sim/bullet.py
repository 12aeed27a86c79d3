"""The one import of PyBullet. Its C module prints a "pybullet build time" banner on file descriptor 2 at
import, in every process (each evaluate worker too); fd 2 points at /dev/null while it loads, and is restored
after, so the user's stderr carries only what the project means to say."""

from __future__ import annotations

import os
import sys


def _import_quietly():
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


pb = _import_quietly()
