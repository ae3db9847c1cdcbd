"""``python -m sb3_teampref.train ...``: the same as ``sb3-teampref train ...`` (rl_zoo3's train)."""

import sys

from sb3_teampref.zoo.cli import main

if __name__ == "__main__":
    main(["train", *sys.argv[1:]])
