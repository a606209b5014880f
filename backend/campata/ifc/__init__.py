"""Pure IFC topics: opening files with typed errors, units, georeferencing."""
