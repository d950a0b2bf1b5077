"""Paths a request may write (issue 16 item 1): only inside configured folders, never over a file."""

from __future__ import annotations

import pytest

from hsehv_ros.paths import PathRefused, check_writable, open_new


def test_no_folder_configured_refuses_every_path(tmp_path):
    with pytest.raises(PathRefused, match='not allowed'):
        check_writable(tmp_path / 'a.csv', allowed_dirs=[])


def test_inside_only_after_dotdot_and_symlinks(tmp_path):
    allowed = tmp_path / 'allowed'
    allowed.mkdir()
    (allowed / 'out').symlink_to(tmp_path, target_is_directory=True)
    assert check_writable(allowed / 'new.csv', allowed_dirs=[str(allowed)]) == allowed / 'new.csv'
    for path in (allowed / '..' / 'x.csv', allowed / 'out' / 'x.csv', allowed):
        with pytest.raises(PathRefused):
            check_writable(path, allowed_dirs=[str(allowed)])


def test_existing_file_only_with_overwrite(tmp_path):
    f = tmp_path / 'a.csv'
    f.write_text('keep\n')
    with pytest.raises(PathRefused, match='overwriting is not allowed'):
        check_writable(f, allowed_dirs=[str(tmp_path)])
    assert check_writable(f, allowed_dirs=[str(tmp_path)], overwrite=True) == f


def test_open_new_refuses_a_file_or_symlink_put_there_after_the_check(tmp_path):
    path = check_writable(tmp_path / 'a.csv', allowed_dirs=[str(tmp_path)])
    victim = tmp_path / 'victim'
    victim.write_text('keep\n')
    path.symlink_to(victim)
    with pytest.raises(OSError):
        open_new(path)
    with pytest.raises(OSError):
        open_new(path, overwrite=True)  # O_NOFOLLOW: a symlink is never followed
    assert victim.read_text() == 'keep\n'
    path.unlink()
    with open_new(path) as handle:
        handle.write('new\n')
    with pytest.raises(FileExistsError):
        open_new(path)
    assert path.read_text() == 'new\n'
