"""The guard every executable's ``main`` runs under: Ctrl-C ends a node or a tool without a traceback.

A SIGINT (Ctrl-C, or roslaunch stopping its nodes) raises KeyboardInterrupt wherever the main
thread is: in an import, before ``rospy.init_node`` installs its handler, or in a
``rospy.sleep``/``wait_for_message`` that rospy ends with ROSInterruptException (a
KeyboardInterrupt too); a node stopped while ``init_node`` waits for the master gets a
ROSInitException instead. Each is a normal way to stop, not an error: the process exits with
status 130 (the shell's code for SIGINT), or 0 when rospy itself was shutting down. Every other
exception propagates unchanged. The executables import their module inside the guard, so this
module imports nothing heavy.

:func:`spin` is every node's ``rospy.spin()``, with what the node built before it (models,
planners, modules) frozen out of Python's garbage collector: a full collection would otherwise
walk all of it, a pause of hundreds of milliseconds that holds back every message the node
sends meanwhile (a command arriving after its start, joint states arriving late).
"""

from __future__ import annotations

import contextlib
import gc
import sys
from collections.abc import Iterator

INTERRUPTED = 130  # 128 + SIGINT


@contextlib.contextmanager
def quiet_interrupt() -> Iterator[None]:
    """Run the block; a KeyboardInterrupt, or a rospy error of a shutdown under way, exits quietly."""
    try:
        yield
    except KeyboardInterrupt as err:
        rospy = sys.modules.get("rospy")
        shutting_down = rospy is not None and isinstance(err, rospy.ROSInterruptException)
        raise SystemExit(0 if shutting_down else INTERRUPTED) from None
    except Exception as err:
        rospy = sys.modules.get("rospy")
        if rospy is not None and isinstance(err, rospy.ROSException) and rospy.core.is_shutdown_requested():
            raise SystemExit(0) from None
        raise


def spin() -> None:
    """Freeze what the node has built so far (gc.freeze), then rospy.spin()."""
    import rospy

    gc.collect()
    gc.freeze()
    rospy.spin()
