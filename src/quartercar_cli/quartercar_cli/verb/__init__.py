"""One module per `quartercar` verb: argument parsing and printing only."""
