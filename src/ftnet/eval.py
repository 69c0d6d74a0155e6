"""``python -m ftnet.eval``: Table II's protocols for one or more policies (:mod:`ftnet.evaluation.table2`)."""

from ftnet.evaluation.table2 import main

if __name__ == "__main__":
    main()
