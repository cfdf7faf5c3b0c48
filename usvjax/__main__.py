import sys

from usvjax.cli import main

sys.exit(main())
