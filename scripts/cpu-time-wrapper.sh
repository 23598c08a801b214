#!/bin/bash
# Runs the package's LIGGGHTS driver and records the CPU time it used (user + system,
# seconds, per MPI rank) in cpu_time_rank<N>.txt in the working directory, the run
# folder: on a shared machine wall time x ranks overstates a run's cost.
# Usage (intruder.study.hypotheses --cpu-time): as the driver of intruder.stage.run_stage.
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
driver="${INTRUDER_DRIVER:-$here/build/liggghts-intruder}"
rank="${OMPI_COMM_WORLD_RANK:-0}"
exec /usr/bin/python3 - "$driver" "$rank" "$@" <<'PY'
import os, signal, sys
driver, rank, args = sys.argv[1], sys.argv[2], sys.argv[3:]
pid = os.fork()
if pid == 0:
    # the run ends with the wrapper, however the wrapper ends (kill -9 included): Linux's
    # PR_SET_PDEATHSIG (1) sends it SIGTERM when its parent dies
    import ctypes
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)
    if os.getppid() == 1:  # the wrapper died before prctl took effect
        os._exit(128 + signal.SIGTERM)
    os.execv(driver, [driver] + args)
# a signal to the wrapper (the runner stopping the run) goes on to the run itself
for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
    signal.signal(sig, lambda s, f: os.kill(pid, s))
while True:
    try:
        _, status, ru = os.wait4(pid, 0)
        break
    except InterruptedError:
        continue
with open(f"cpu_time_rank{rank}.txt", "w") as f:
    f.write(f"user_s = {ru.ru_utime}\nsystem_s = {ru.ru_stime}\n")
sys.exit(os.waitstatus_to_exitcode(status) if hasattr(os, "waitstatus_to_exitcode") else status >> 8)
PY
