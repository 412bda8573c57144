"""Studies: the Table I grid and condition sweeps, their runners (local process pool or Ray)
and their on-disk cache of finished units. Reports are made by hrl_mujoco.eval."""
