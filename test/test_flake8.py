"""ament_flake8 on the package, as `colcon test` runs it in a ROS 2 install (skipped without)."""

import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    main_with_errors = pytest.importorskip(
        'ament_flake8.main', reason='ament_flake8 is not installed (make lint runs flake8)'
    ).main_with_errors
    rc, errors = main_with_errors(argv=[])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
