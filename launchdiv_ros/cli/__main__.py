import sys

from launchdiv_ros.cli import main

sys.exit(main())
