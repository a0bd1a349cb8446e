"""One module per command-line verb; see :mod:`harness.cli` for the interface each one meets."""
