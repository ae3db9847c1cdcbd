"""``python -m sb3_teampref.zoo <script> ...``: the same as ``sb3-teampref <script> ...``."""

from sb3_teampref.zoo.cli import main

main()
