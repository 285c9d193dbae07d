import sys

from collabots_ros.cli import main

sys.exit(main())
