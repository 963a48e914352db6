"""The compute stages of `granstab reproduce`. Each writes its results into
the output directory and returns nothing the figures need: the figures read
the files (granstab.reproduce.figures).

* aqs: the AQS runs with bracketed events (Figs. 1, 3, 4, 12);
* scans: the dense N = 10 scan (Fig. 2) and the scan across one pair's life (Fig. 3);
* kicks: the states of the main run ranked for a kick along their dominant pair;
* dynamics: Newtonian, spiral and damped runs after the kick (Figs. 5-11);
* laws: AQS with the other contact laws (Fig. 12);
* bench: per-step costs at the full run's N, and the full run's estimate.
"""
