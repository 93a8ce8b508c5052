import sys

from xhgp.cli import main

sys.exit(main())
