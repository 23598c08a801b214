"""Post-processing for the liggghts-intruder package (run with /usr/bin/python3).

Modules:
    dumps   -- read LIGGGHTS text dumps (per-atom custom dumps and dump local)
    chains  -- strong force chains: segments, the Fig. 5-style side view, VTK
"""
