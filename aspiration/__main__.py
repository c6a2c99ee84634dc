import sys

from aspiration.cli import main

sys.exit(main())
