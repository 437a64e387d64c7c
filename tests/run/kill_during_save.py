"""A tiny run (the fake learner) that kills itself with SIGKILL inside a checkpoint write.

`python kill_during_save.py RUN_DIR SAVE KILL_AT`: from the start of the run's SAVE-th
checkpoint save (1-based), every Python call into orbax in any thread is counted, and the
KILL_AT-th one sends SIGKILL to this process: a kill at a point of orbax's write (its array
writes, metadata, the commit's rename) that a given count makes reproducible. KILL_AT 0 kills
nothing and prints the count instead, to choose the points from.
"""

from __future__ import annotations

import os
import signal
import sys
import threading

from fake_learner import make_fake_learner, tiny_config

from hrl4in_jax.run import runner
from hrl4in_jax.run.checkpoints import Checkpoints
from hrl4in_jax.run.run_config import RunConfig
from hrl4in_jax.run.run_folder import RunFolder

UPDATES = 9
RUN = RunConfig(progress="off", log_tensorboard=False, checkpoint_every=1)


def main(run_dir: str, save: int, kill_at: int) -> None:
    counted = [0]
    saves = [0]

    def count(frame, event, arg):
        if event == "call" and "orbax" in frame.f_code.co_filename:
            counted[0] += 1
            if counted[0] == kill_at:
                os.kill(os.getpid(), signal.SIGKILL)

    real_save = Checkpoints.save

    def save_and_count(self, *args, **kwargs):
        saves[0] += 1
        if saves[0] == save:
            threading.setprofile(count)  # the threads orbax starts from now on
            sys.setprofile(count)
        return real_save(self, *args, **kwargs)

    Checkpoints.save = save_and_count
    config = tiny_config(UPDATES, num_seeds=2)
    folder = RunFolder(run_dir).create()
    runner.run_chunked(runner.SeedChunks(make_fake_learner()), config, RUN, folder, "kill")
    sys.setprofile(None)
    print(counted[0])


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
