"""pytest set-up of the chapters under nbval: their kernels run with the test flag set.

A chapter reads the flag as ``workbook.running_as_notebook`` (False here) and runs its long
studies at a smaller size; ``make notebooks`` and a reader's JupyterLab run them at full size.
The kernels nbval starts inherit this process's environment.
"""

import os

from workbook import TEST_ENV_VAR

os.environ[TEST_ENV_VAR] = "1"
