"""A scheduler address that dask cannot reach from the command line is one clear line naming
the addresses that are accepted."""

import pytest
from test_cli import assert_one_clear_line, snakelab

from snakelab.engine import check_scheduler


@pytest.mark.parametrize("address", ["inproc://x", "inproc://10.0.0.1/123/1"])
def test_an_in_process_address_is_refused_naming_the_accepted_ones(address):
    with pytest.raises(ValueError, match=r"tcp://host:8786.*an in-process scheduler") as exc:
        check_scheduler(address)
    assert "unpack" not in str(exc.value)


def test_the_cli_refuses_an_in_process_scheduler_in_one_line(tmp_path):
    run = snakelab("generate", "--frames", "3", "--scheduler", "inproc://x", "--cache-dir", str(tmp_path / "c"),
                   "--no-progress", cwd=tmp_path)
    assert_one_clear_line(run, 2, "snakelab generate: error:", "tcp://host:8786", "inproc://x")
    assert not (tmp_path / "c").exists()
