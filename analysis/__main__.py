"""``python3 -m analysis <verb>``: see analysis/cli/main.py."""
import sys

from analysis.cli.main import main

sys.exit(main())
