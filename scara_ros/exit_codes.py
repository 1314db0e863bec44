"""Exit codes of the ``scara`` command, shared by its parser (cli) and its commands."""

OK, FAILED, USAGE, NO_NODE, INTERRUPTED = 0, 1, 2, 3, 130
