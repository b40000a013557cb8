"""The shell as a user gets it, for the pseudo-terminal tests: ``run_shell.py MODEL OUT HISTORY SEED
[TASK]``; TASK defaults to ball_in_box, and ``-`` leaves it out (the shell opens the run's task)."""

import sys
from pathlib import Path

import torch

from langcompo.shell import shell_command

if __name__ == "__main__":
    torch.set_num_threads(1)
    model, out, history, seed = sys.argv[1:5]
    task = sys.argv[5] if len(sys.argv) > 5 else "ball_in_box"
    sys.exit(shell_command(None if task == "-" else task, Path(model), seed=int(seed), segmenter="oracle",
                           out_dir=Path(out), history_file=Path(history), video=False))
