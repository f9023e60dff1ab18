"""python -m passive_compensation_ros.studies.study: the study command."""

from . import main

raise SystemExit(main())
