"""The ``blocks`` command line."""
