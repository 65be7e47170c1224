"""``python -m fuzzy_foaic``: the command line, as the ``fuzzy-foaic`` entry point runs it."""

from ._entry import main

raise SystemExit(main())
