import sys

from mrta_opt.cli import main

sys.exit(main())
