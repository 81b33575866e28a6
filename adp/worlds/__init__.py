"""BARN worlds: the benchmark's geometry, world directories, the generator, OT and splits.

- geometry: the constants of the benchmark's layout (cell, cylinders, walls, start, goal).
- layout: World, load_world(), world_ids(), write_world(), default_world_dir().
- generator: the project's own generator of the BARN recipe (``adp worlds generate``).
- metrics: the difficulty metrics reproduced from the official files.
- optimal_time: path length L and optimal time OT, from a path file or a planned path.
- splits: train / test / hard50 (adp/data/splits.json), split_ids().
- cli: the ``adp worlds`` command group.
"""
