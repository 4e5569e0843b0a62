"""A child that a test stops with SIGINT starts with SIGINT at its default action.

A shell that starts a job in the background (`make test &`, `nohup ...`, a CI runner's
non-interactive shell) starts it with SIGINT ignored, and an ignored SIGINT is inherited
through fork and exec. Python then keeps it ignored (no KeyboardInterrupt, as any Unix
program started so), and asyncio.run installs no handler of its own: a test's Ctrl-C
went nowhere and the test timed out after 60 s (`flyer preflight`'s three waits, in a
`make test-loaded` started from a background shell). A person's Ctrl-C reaches a
foreground program with the default action: that is what these tests are about.
"""

from __future__ import annotations

import signal


def sigint_as_in_a_terminal() -> None:
    """`preexec_fn` for subprocess.Popen: SIGINT back to its default action and
    unblocked, in the child only (between fork and exec)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
