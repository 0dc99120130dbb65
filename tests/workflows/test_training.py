import numpy as np

from procmem.workflows.training import PRIOR_SMOOTHING, action_prior


def test_action_prior_weighs_down_what_is_never_done_to_an_object():
    objects = np.array(["cup", "toaster", "toy"])
    actions = np.array(["grasp", "idle", "push_down", "put_down"])
    truth = np.array(["push_down"] * 31 + ["grasp"] * 10 + ["put_down"] * 5 + ["idle"] * 40)
    acted_on = np.array(["toaster"] * 31 + ["toy"] * 15 + [""] * 40)
    prior = action_prior(objects, actions, truth, acted_on)
    assert prior.shape == (3, 4)
    assert np.all(prior[:, 1] == 1.0)  # idle is never weighed
    assert np.all(prior[0] == 1.0)  # never acted on: no evidence either way
    s = PRIOR_SMOOTHING
    assert prior[1, 2] == 1.0 and np.isclose(prior[1, 0], s / (31 + s)) and prior[1, 0] == prior[1, 3]
    assert prior[2, 0] == 1.0 and np.isclose(prior[2, 3], (5 + s) / (10 + s))
    assert np.isclose(prior[2, 2], s / (10 + s))
