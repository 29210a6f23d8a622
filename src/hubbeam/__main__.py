"""``python -m hubbeam``: the command line."""

from ._entry import main

main()
