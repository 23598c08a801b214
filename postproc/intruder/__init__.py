"""Post-processing, study runner and mismatch diagnosis of the liggghts-intruder package.

Three products, each a subpackage, over two shared modules:

    runs       -- one run = one folder with meta.json; running a LIGGGHTS stage (shared)
    dumps      -- read LIGGGHTS text dumps (per-atom custom dumps and dump local) (shared)
    study      -- the paper's test programme (Table 2) as a resumable study, local or SLURM
    paper      -- the paper's measures, figures and claims table; force-chain pictures
    diagnosis  -- compare a load-cell recording with the model, locate, explain, fit

Nothing in runs/dumps imports a subpackage; the subpackages do not import each other.
Run with Debian's interpreter, /usr/bin/python3 (Debian's numpy, pandas, scipy, matplotlib).
"""
