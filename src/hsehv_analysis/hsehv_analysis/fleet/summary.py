"""What a fleet run did, in a few lines (:class:`FleetSummary`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class FleetSummary:
    """What a fleet run did."""

    files: int = 0
    """Recordings found."""
    skipped: int = 0
    """Already in the table (same path, size and mtime)."""
    analysed: int = 0
    runs: int = 0
    incomplete_runs: int = 0
    failed: int = 0
    """Files of this run that failed."""
    killed: int = 0
    """Of them, files that killed workers (KilledWorker)."""
    failed_in_table: int = 0
    """Files whose row in the table says failed, from this run or an earlier one."""
    runs_in_table: int = 0
    """Runs the table holds, from this run and earlier ones."""
    wall_s: float = 0.0
    interrupted: bool = False

    def lines(self) -> list[str]:
        """Human-readable summary."""
        rate = self.analysed / self.wall_s if self.wall_s > 0 else 0.0
        out = [
            (
                f'files      {self.files} found, {self.skipped} already done, {self.analysed} analysed '
                f'({rate:.1f} files/s)'
            ),
            (
                f'runs       {self.runs} new ({self.incomplete_runs} incomplete); '
                f'{self.runs_in_table} in the table'
            ),
            (
                f'failures   {self.failed} files ({self.killed} killed workers); '
                f'{self.failed_in_table} in the table'
                + (': exit 2 (--retry-failed tries them again)' if self.failed_in_table else '')
            ),
            f'time       {self.wall_s:.1f} s',
        ]
        if self.interrupted:
            out.append('interrupted: the files done so far are in the table; run again to finish')
        return out
