"""``python -m ftnet.fault_zoo``: every policy over the fault zoo's rows (:mod:`ftnet.evaluation.fault_zoo`)."""

from ftnet.evaluation.fault_zoo import main

if __name__ == "__main__":
    main()
