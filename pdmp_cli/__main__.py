"""``python -m pdmp_cli`` runs the ``pdmp`` command."""

from pdmp_cli.cli.app import main

if __name__ == "__main__":
    main()
