import sys

from warpsph.cli import main

sys.exit(main())
