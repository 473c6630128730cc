"""The command line: a thin typer layer over the core and the readers and writers."""
