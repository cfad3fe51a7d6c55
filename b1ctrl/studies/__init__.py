"""Studies that reproduce the paper, one module per section; each returns data and adds to a Report."""
