"""python -m passive_compensation_ros.studies.bench: run the benchmark sections."""

from . import main

raise SystemExit(main())
