"""ament_pep257 on the package, as `colcon test` runs it in a ROS 2 install (skipped without)."""

import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    main = pytest.importorskip(
        'ament_pep257.main', reason='ament_pep257 is not installed (make lint runs pydocstyle)'
    ).main
    rc = main(argv=['.', 'test'])
    assert rc == 0, 'Found code style errors / warnings'
