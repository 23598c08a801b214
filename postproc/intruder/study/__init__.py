"""The paper's test programme as a resumable study (locally or as a SLURM job array)."""
