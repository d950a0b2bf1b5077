"""The optimiser's work on recorded rides: the ``~/identify`` service and the ``ride_path`` of ``~/optimise``.

* ``~/identify`` (hsehv_msgs/srv/Identify): identify k, c, the modes and the rail PSD of the car
  measured in a recording on the node's machine (:func:`hsehv_opt.identify.identify`). The car's
  m, J and l2 default to the node's parameters (``mass``, ``inertia``, ``lower_shoe_distance``);
  the upper shoe distance l1 has no default in the optimiser and must be given. The node keeps the
  identification (by path, topic, car and the recording's size and time stamp).
* ``~/optimise`` with ``ride_path``: optimises the car identified from that recording by an earlier
  ``~/identify`` call (:func:`hsehv_opt.ride_opt.optimise_from_ride`); without one it is refused,
  since the request carries no l1.

Every path is checked first (:func:`hsehv_ros.paths.check_readable`): a regular file or a bag
folder, inside ``allowed_dirs`` when given; FIFOs and devices are refused at once. Replies and logs
name the path and what is wrong, never the content of the file (reader errors are reported by kind).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from hsehv_msgs.srv import Identify

from hsehv_analysis.errors import (
    NoRunError,
    RecordingError,
    TopicNotFoundError,
    UnsupportedFormatError,
)
from hsehv_opt.config import OptimiserConfig
from hsehv_opt.errors import InvalidInputError, OptimiserError
from hsehv_opt.identify import Identification, IdentificationError, identify
from hsehv_opt.ride_opt import RideOptimisation, optimise_from_ride
from hsehv_ros.paths import PathRefused, check_readable

_KINDS = (
    (
        UnsupportedFormatError,
        'unsupported format (expected a bag folder, .mcap, .db3, EVA-625 export or CSV)',
    ),
    (TopicNotFoundError, 'no such acceleration topic in the bag'),
    (NoRunError, 'no run found (no vertical motion)'),
    (RecordingError, 'not a readable recording (corrupt, truncated, empty or inconsistent)'),
)


def safe_reason(path: str, exc: Exception) -> str:
    """One line on why ``path`` could not be used, never quoting the file's content."""
    cause = exc.__cause__
    for kind, text in _KINDS:
        if isinstance(cause, kind) or isinstance(exc, kind):
            return f'{path}: {text}'
    if isinstance(exc, (IdentificationError, InvalidInputError, PathRefused)) and cause is None:
        return str(exc)  # our own words: numbers and reasons, no file content
    return f'{path}: {type(exc).__name__}'


def _signature(path: Path) -> tuple:
    """Size and modification time of a file, or of every file of a bag folder."""
    files = sorted(p for p in path.rglob('*') if p.is_file()) if path.is_dir() else [path]
    return tuple((str(p), p.stat().st_size, p.stat().st_mtime_ns) for p in files)


class RideServices:
    """``~/identify`` and the ride part of ``~/optimise`` on the optimiser node."""

    def __init__(
        self,
        node,
        group,
        config: Callable[[], OptimiserConfig],
        allowed_dirs: Callable[[], Sequence[str]] = lambda: (),
    ) -> None:
        self.node = node
        self._config = config
        self._allowed = allowed_dirs
        self._known: dict[tuple, Identification] = {}
        self._lock = threading.Lock()
        node.create_service(Identify, '~/identify', self.on_identify, callback_group=group)

    def check_path(self, path: str) -> Path:
        """The resolved path of a recording a request names, or PathRefused with the reason."""
        return self._check(path)

    def _check(self, path: str) -> Path:
        return check_readable(path.strip(), allowed_dirs=tuple(self._allowed()), directories=True)

    @staticmethod
    def _key(path: Path, topic: str, car: tuple[float, float, float, float]) -> tuple:
        return (str(path), topic, car, _signature(path))

    def on_identify(self, req: Identify.Request, resp: Identify.Response) -> Identify.Response:
        resp.success = False
        text = req.path.strip()
        try:
            path = self._check(text)
            cfg = self._config()
            car = tuple(
                float(v) if v else float(d)
                for v, d in (
                    (req.mass, cfg.mass),
                    (req.inertia, cfg.inertia),
                    (req.upper_shoe_distance, 0.0),
                    (req.lower_shoe_distance, cfg.lower_shoe_distance),
                )
            )
            if not all(math.isfinite(v) and v > 0.0 for v in car):
                raise InvalidInputError(
                    'mass, inertia and the shoe distances must be finite and > 0 '
                    '(upper_shoe_distance has no default: give l1)'
                )
            m, J, l1, l2 = car
            topic = req.topic.strip()
            self.node.get_logger().info(f'identifying the car in {text}')
            ident = identify(path, m=m, J=J, l1=l1, l2=l2, topic=topic or None)
        except (PathRefused, OptimiserError, RecordingError, ValueError) as exc:
            resp.message = f'refused: {safe_reason(text, exc)}'
            self.node.get_logger().warning(resp.message)
            return resp
        except Exception as exc:  # report by kind, keep serving
            resp.message = f'failed: {safe_reason(text, exc)}'
            self.node.get_logger().error(resp.message)
            return resp
        with self._lock:
            self._known[self._key(path, topic, car)] = ident
        resp.k = float(ident.k)
        resp.c = float(ident.c)
        resp.mode_frequency = [float(md['f_hz']) for md in ident.modes]
        resp.mode_damping = [float(md['zeta']) for md in ident.modes]
        resp.rail_wavenumber = [float(v) for v in ident.rail_wavenumber]
        resp.rail_psd = [float(v) for v in ident.rail_psd]
        resp.fit = float(ident.fit)
        summary = (
            f'k = {ident.k:.4g} +- {ident.k_std:.2g} N/m, c = {ident.c:.4g} +- {ident.c_std:.2g} N s/m, '
            f'first mode {ident.modes[0]["f_hz"]:.3f} Hz, rail rms {1e3 * ident.rail_rms():.3f} mm, '
            f'joint steps rms {1e3 * ident.joint_rms:.3f} mm, fit R^2 {ident.fit:.3f}'
        )
        resp.success = bool(ident.trusted)
        resp.message = summary if ident.trusted else f'not trusted: {"; ".join(ident.warnings)} ({summary})'
        self.node.get_logger().info(resp.message)
        return resp

    def identification_for(
        self, path_text: str, topic: str, cfg: OptimiserConfig
    ) -> tuple[Identification, Path]:
        """The identification an earlier ``~/identify`` made of this recording (unchanged since)."""
        path = self._check(path_text)
        with self._lock:
            for key, ident in self._known.items():
                if key[0] == str(path) and key[1] == topic.strip() and key[3] == _signature(path):
                    return ident, path
        raise InvalidInputError(
            f'{path_text}: call ~/identify on this recording first (the optimise request '
            'carries no upper shoe distance), or it changed since'
        )

    def optimise(
        self, cfg: OptimiserConfig, req, *, progress=None, cancel=None, evaluator=None
    ) -> RideOptimisation:
        """Optimise the car identified from ``req.ride_path`` (bounds from the request when given)."""
        ident, _ = self.identification_for(req.ride_path, req.ride_topic, cfg)
        lower = list(req.lower) if any(v != 0.0 for v in req.lower) else None
        upper = list(req.upper) if any(v != 0.0 for v in req.upper) else None
        car = ident.car
        return optimise_from_ride(
            cfg,
            ident,
            m=car.m,
            J=car.J,
            l1=car.l1,
            l2=car.l2,
            lower=lower,
            upper=upper,
            progress=progress,
            cancel=cancel,
            evaluator=evaluator,
        )

    @staticmethod
    def describe(ride: RideOptimisation) -> str:
        """What the response message adds for a ride: measured vs chosen over the same rails, trade-off."""
        t = ride.tradeoff
        pos = t['chosen_position_in_bounds']
        return (
            f'; measured car d1 {ride.measured_d1.mean():.4g} -> chosen {ride.chosen_d1.mean():.4g} m/s^2 '
            f'over the same {len(ride.chosen_d1)} rails; front d1 width {t["front_width"]["d1_m_s2"]:.3g} '
            f'm/s^2 and f1 {t["front_width"]["d2_hz"]:.3g} Hz wide '
            f'({"a trade-off" if t["front_is_tradeoff"] else "NOT a trade-off"}), '
            f'chosen at k {pos["k"]:.2f}, c {pos["c"]:.2f}, L {pos["L"]:.2f} of the bounds'
            + ''.join(
                f'; {n} on its bound (d1 {100 * t["bound_sensitivity"][n]:+.1f} % at mid-range)'
                for n in t['bound_limited']
            )
            + ('; genuine trade-off' if t['genuine'] else '')
        )
