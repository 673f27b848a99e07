import numpy as np

import edmd

from conftest import same_arrays, small_state


class Every:
    def __init__(self, dc=None, dt=None):
        self.dc, self.dt, self.seen = dc, dt, []
        self.nc, self.nt = dc, dt

    def next_trigger(self, sim):
        return self.nc, self.nt

    def __call__(self, sim):
        self.seen.append((sim.collisions, sim.time))
        if self.dc:
            while self.nc <= sim.collisions:
                self.nc += self.dc
        if self.dt:
            while self.nt <= sim.time:
                self.nt += self.dt


def test_observers_fire_exactly_and_do_not_perturb(dim):
    state = small_state(dim, seed=5)
    plain = edmd.Simulation(state, restitution=0.9).run(collisions=5000)
    watched = edmd.Simulation(state, restitution=0.9)
    by_c, by_t = Every(dc=700), Every(dt=0.25)
    watched.attach(by_c).attach(by_t)
    watched.run(collisions=5000)
    assert [c for c, _ in by_c.seen] == list(range(700, 5000, 700))
    times = [t for _, t in by_t.seen]
    assert len(times) > 3
    np.testing.assert_allclose(times, 0.25 * np.arange(1, len(times) + 1), rtol=0, atol=1e-12)
    # every engine array, the scalars (times, virial, dissipated energy) included
    assert same_arrays(plain, watched)
    assert watched.virial_sum == plain.virial_sum
    assert watched.dissipated_energy == plain.dissipated_energy
    assert watched.counters == plain.counters
