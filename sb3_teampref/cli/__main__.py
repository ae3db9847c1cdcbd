"""``python -m sb3_teampref.cli <verb> ...``: the same as ``sb3-teampref <verb> ...``."""

from sb3_teampref.cli.main import main

main()
