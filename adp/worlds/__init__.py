"""BARN worlds: the geometry of the benchmark, the official layout reader, and the generator."""
