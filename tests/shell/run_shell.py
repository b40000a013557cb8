"""The shell as a user gets it, for the pseudo-terminal test: ``run_shell.py MODEL OUT HISTORY SEED``."""

import sys
from pathlib import Path

import torch

from langcompo.shell import shell_command

if __name__ == "__main__":
    torch.set_num_threads(1)
    model, out, history, seed = sys.argv[1:5]
    sys.exit(shell_command("ball_in_box", Path(model), seed=int(seed), segmenter="oracle", out_dir=Path(out),
                           history_file=Path(history), video=False))
