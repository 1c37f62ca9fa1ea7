"""``python -m cli`` is the ``gozone`` command."""
import sys

from cli.main import main

sys.exit(main())
