"""The quartercar command line: one module per verb (simulate, study, metrics, loop, ...), argparse and printing."""
