"""Nothing to set up: the package picks its OpenGL backend itself when something renders."""
