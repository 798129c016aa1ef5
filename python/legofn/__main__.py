import sys

from legofn.cli import main

sys.exit(main())
