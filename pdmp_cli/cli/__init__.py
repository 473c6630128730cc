"""The command line: a thin typer layer over the core and the readers and writers."""

import os

# typer builds a pydantic validator for every option, and pydantic then scans every installed
# distribution's entry points for plugins (~30 ms at each start of pdmp). pdmp uses none.
os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
