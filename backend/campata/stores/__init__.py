"""Infrastructure clients: the graph store and the data lake, each behind one interface."""
