"""``python -m sb3_teampref.zoo <script> ...``: the same as ``sb3-teampref <script> ...``.

The command lives in the CLI layer (:mod:`sb3_teampref.cli`), run by name so that the ``zoo``
folder never imports it (``setup.cfg``'s import contract).
"""

import runpy

runpy.run_module("sb3_teampref.cli", run_name="__main__", alter_sys=True)
