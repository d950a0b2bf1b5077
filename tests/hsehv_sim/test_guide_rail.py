"""Guide-rail profile (FRA alignment PSD + rail-joint steps) and the simulated measured ride."""

import numpy as np
import pytest
from scipy import signal

from hsehv_analysis.recordings.simride import ride_recording, write_ride
from hsehv_sim.car import KLK2
from hsehv_sim.errors import InvalidParameterError
from hsehv_sim.motion import JerkLimitedTrip
from hsehv_sim.rail import GuideRailProfile, fra_alignment_psd, profile_from_config
from hsehv_sim.ride import simulate_ride
from hsehv_sim.trip import simulate_trip


def _numeric_slope(profile, h):
    eps = 1e-5
    return (profile.evaluate(h + eps)[0] - profile.evaluate(h - eps)[0]) / (2 * eps)


def test_psd_of_a_realisation_matches_the_stated_psd():
    p = GuideRailProfile(joint_rms=0.0, seed=3)
    dh = 0.02
    h = p.start + np.arange(0.0, p.length, dh)
    dev, _ = p.evaluate(h)
    n, s = signal.welch(dev[:, 0], fs=1.0 / dh, nperseg=4096)
    band = (n > 0.05) & (n < 2.0)
    expected = fra_alignment_psd(n[band], scale=p.roughness_scale)
    ratio = s[band] / expected
    # Welch estimate of a Gaussian process: the mean ratio is 1 within a few per cent
    assert np.mean(ratio) == pytest.approx(1.0, rel=0.1)
    assert 0.5 < np.median(ratio) < 1.5


def test_rails_are_independent_and_seeded():
    h = np.linspace(0.0, 200.0, 5001)
    a = GuideRailProfile(seed=1).evaluate(h)[0]
    assert np.array_equal(a, GuideRailProfile(seed=1).evaluate(h)[0])
    assert not np.allclose(a, GuideRailProfile(seed=2).evaluate(h)[0])
    assert abs(np.corrcoef(a[:, 0], a[:, 1])[0, 1]) < 0.5


def test_slope_is_the_derivative_away_from_joints():
    p = GuideRailProfile(seed=5)
    h = np.linspace(1.0, 4.0, 301)  # inside the first rail section (joints at 0, 5, 10 ...)
    _, slope = p.evaluate(h)
    np.testing.assert_allclose(slope, _numeric_slope(p, h), rtol=1e-3, atol=1e-8)


def test_joint_steps_are_at_the_stated_heights_and_sizes():
    p = GuideRailProfile(
        roughness_scale=0.0,
        joint_rms=0.3e-3,
        joint_spacing=5.0,
        joint_offset=1.0,
        offset_sections=(21.0,),
        section_offset=1.0e-3,
        seed=7,
    )
    heights, steps = p.joints(0.0, 60.0)
    np.testing.assert_allclose(heights, np.arange(1.0, 60.0, 5.0))
    below, _ = p.evaluate(heights - 0.2)
    above, _ = p.evaluate(heights + 0.2)
    np.testing.assert_allclose(above - below, steps, atol=1e-12)
    # the section out of line: 1 mm more at 21 m, 1 mm less at 26 m than the random steps alone
    plain = GuideRailProfile(
        roughness_scale=0.0, joint_rms=0.3e-3, joint_spacing=5.0, joint_offset=1.0, seed=7
    ).joints(0.0, 60.0)[1]
    diff = steps - plain
    assert diff[4, 0] == pytest.approx(1e-3) and diff[5, 0] == pytest.approx(-1e-3)
    assert np.count_nonzero(np.abs(diff) > 1e-12) == 2
    # a step is crossed over `ramp` with the slope step/ramp
    _, slope = p.evaluate(np.array([heights[4]]))
    assert slope[0, 0] == pytest.approx(steps[4, 0] / p.ramp)


def test_offset_section_must_start_at_a_joint():
    with pytest.raises(InvalidParameterError, match='joint'):
        GuideRailProfile(offset_sections=(12.3,))


def test_heights_outside_the_realisation_are_refused():
    p = GuideRailProfile(length=100.0)
    with pytest.raises(InvalidParameterError, match='covers'):
        p.evaluate(np.array([150.0]))


def test_from_config():
    p = profile_from_config({'type': 'guide_rail', 'seed': 2, 'offset_sections': [10.0]})
    assert isinstance(p, GuideRailProfile) and p.offset_sections == (10.0,)


# --- the simulated measured ride -------------------------------------------------------------


MOTION = JerkLimitedTrip(travel=60.0, speed=5.0, start_height=3.7)


@pytest.fixture(scope='module')
def ride():
    return simulate_ride(
        KLK2, rail=GuideRailProfile(seed=1), motion=MOTION, sample_rate=256.0, noise_rms=5e-3, seed=2
    )


def test_ride_is_sampled_as_the_instrument_with_noise(ride):
    assert ride.sample_rate == 256.0
    assert np.allclose(np.diff(ride.t), 1 / 256.0)
    assert ride.t[-1] == pytest.approx(MOTION.duration, abs=1 / 256.0)
    rest = ride.t < MOTION.dwell - 0.2  # at rest on its shoes: only the sensor noise
    for axis in (ride.x, ride.y, ride.z):
        assert np.std(axis[rest]) == pytest.approx(5e-3, rel=0.15)
    assert np.std(ride.x) == pytest.approx(5e-3, rel=0.05)


def test_ride_holds_the_trip_response_and_motion(ride):
    truth = simulate_trip(KLK2, rail=ride.rail, motion=MOTION, dt=1 / 1024.0)
    # below the anti-alias corner the decimated response is the model's response: compare both
    # low-passed at 40 Hz (the joints' ramps put content up to the instrument's Nyquist frequency)
    sos = signal.butter(4, 40.0, fs=256.0, output='sos')
    ref = signal.sosfiltfilt(sos, truth.floor_acceleration[::4])
    got = signal.sosfiltfilt(sos, ride.y_clean)
    assert np.max(np.abs(got - ref)) < 0.02 * np.max(np.abs(ref))
    vertical = np.interp(ride.t, truth.t, truth.vertical_acceleration)
    assert np.std(ride.z - vertical) == pytest.approx(5e-3, rel=0.05)
    assert np.max(np.abs(vertical)) == pytest.approx(1.0, abs=1e-3)
    assert ride.height[-1] == pytest.approx(63.7, abs=1e-6)


def test_ride_writes_bag_and_csv_that_the_analyser_reads(ride, tmp_path):
    from hsehv_analysis.iso.analysis import analyse
    from hsehv_analysis.recordings.sources import open_chunks

    for path in (write_ride(ride, tmp_path / 'ride'), write_ride(ride, tmp_path / 'ride.csv')):
        chunks, _, _ = open_chunks(path)
        chunks = list(chunks)
        y = np.concatenate([c.y for c in chunks])
        np.testing.assert_allclose(y, ride.y, rtol=1e-8, atol=1e-12)
    runs = analyse(ride_recording(ride))
    assert len(runs) == 1
    b = runs[0].boundaries
    assert b is not None


def test_joint_crossings_list_both_shoes_of_a_bad_section():
    rail = GuideRailProfile(roughness_scale=0.0, joint_rms=0.0, offset_sections=(30.0,), seed=0)
    r = simulate_ride(KLK2, rail=rail, motion=MOTION, noise_rms=0.0)
    big = r.joint_crossings(min_step=0.5e-3)
    assert [(c['joint_height_m'], c['shoe']) for c in big] == [
        (30.0, 'upper'),
        (35.0, 'upper'),
        (30.0, 'lower'),
        (35.0, 'lower'),
    ]
    first = big[0]
    assert first['centre_height_m'] == pytest.approx(30.0 - KLK2.l1)
    assert np.interp(first['t_s'], r.t, r.height) == pytest.approx(first['centre_height_m'], abs=0.05)
    # the car shakes when a shoe crosses the step: largest response within 0.5 s of a crossing
    t_peak = r.t[np.argmax(np.abs(r.y_clean))]
    assert min(abs(t_peak - c['t_s']) for c in big) < 0.5


def test_tabulated_psd_replaces_the_fra_one():
    n_tab = np.geomspace(0.05, 3.0, 30)
    s_tab = 3.0 * fra_alignment_psd(n_tab, 0.1)
    p = GuideRailProfile(joint_rms=0.0, psd_wavenumbers=tuple(n_tab), psd_values=tuple(s_tab), seed=4)
    np.testing.assert_allclose(p.psd(n_tab), s_tab, rtol=1e-9)
    assert p.psd(np.array([0.01, 4.0])).tolist() == [0.0, 0.0]
    dh = 0.02
    dev, _ = p.evaluate(p.start + np.arange(0.0, p.length, dh))
    n, s = signal.welch(dev[:, 1], fs=1.0 / dh, nperseg=4096)
    band = (n > 0.1) & (n < 2.5)
    assert np.mean(s[band] / (3.0 * fra_alignment_psd(n[band], 0.1))) == pytest.approx(1.0, rel=0.1)
    with pytest.raises(InvalidParameterError, match='increasing'):
        GuideRailProfile(psd_wavenumbers=(0.2, 0.1), psd_values=(1e-8, 1e-8))
