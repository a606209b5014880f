"""Commands of the ``campata`` CLI, one module per part of the platform."""
