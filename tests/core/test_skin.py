import cv2
import numpy as np

from procmem.core.skin import SkinHistogram, even_window, largest_blob, lut_index, rule_predict, skin_rule
from tests.core.scenes import SKIN_BGR


def test_rule_on_known_colours():
    pixels = np.array([SKIN_BGR, (255, 0, 0), (0, 255, 0), (128, 128, 128), (0, 0, 0)], np.uint8)
    assert rule_predict(pixels).tolist() == [True, False, False, False, False]


def test_largest_blob_is_the_known_hand_not_the_small_reddish_patch():
    img = np.full((60, 80, 3), 90, np.uint8)
    img[10:40, 5:35] = SKIN_BGR  # the hand: 900 px
    img[45:55, 60:72] = SKIN_BGR  # a skin-coloured object: 120 px
    blob = largest_blob(skin_rule(img), min_area=50)
    assert blob is not None
    assert blob.box == [5, 10, 30, 30] and blob.area == 900
    assert not blob.mask[45:55, 60:72].any()
    assert largest_blob(skin_rule(img), min_area=1000) is None
    assert largest_blob(np.zeros((10, 10), np.uint8), min_area=1) is None


def test_histogram_learns_a_known_colour_split():
    rng = np.random.default_rng(0)
    skin = np.clip(rng.normal(SKIN_BGR, 6, (2000, 3)), 0, 255).astype(np.uint8)
    other = rng.integers(0, 256, (6000, 3), dtype=np.uint8)
    model = SkinHistogram().fit(np.vstack([skin, other]), np.r_[np.ones(2000, bool), np.zeros(6000, bool)])
    assert model.predict(np.array([SKIN_BGR], np.uint8)).tolist() == [True]
    assert not model.predict(np.array([(255, 0, 0), (10, 200, 10)], np.uint8)).any()
    assert model.mask(np.full((2, 2, 3), SKIN_BGR, np.uint8)).tolist() == [[255, 255], [255, 255]]


def test_lut_index_is_rgb_major():
    assert lut_index(np.array([[0, 0, 255]], np.uint8)).tolist() == [31 << 10]
    assert lut_index(np.array([[255, 0, 0]], np.uint8)).tolist() == [31]


def test_even_window_grows_a_box_to_an_even_origin():
    rows, cols = even_window(3, 5, 4, 2)  # x 3..6, y 5..6
    assert (rows, cols) == (slice(4, 7), slice(2, 7))
    assert even_window(2, 0, 1, 1) == (slice(0, 1), slice(2, 3))
    assert even_window(3, 5, 4, 2, margin=1) == (slice(4, 8), slice(2, 8))
    assert even_window(0, 1, 4, 2, margin=2) == (slice(0, 5), slice(0, 6))


def test_largest_blob_in_its_window_matches_labelling_the_whole_image():
    rng = np.random.default_rng(4)
    for _ in range(20):
        mask = np.zeros((40, 50), np.uint8)
        for _ in range(4):  # a few equal and unequal squares at odd and even places
            x, y, s = int(rng.integers(1, 44)), int(rng.integers(1, 34)), int(rng.integers(3, 8))
            mask[y : y + s, x : x + s] = 255
        opened = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
        k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
        blob = largest_blob(mask, min_area=1)
        assert blob is not None and np.array_equal(blob.mask, labels == k)
        assert blob.box == stats[k, :4].tolist() and blob.area == stats[k, 4]
        x, y, w, h = cv2.boundingRect(mask)  # a window holding every set pixel gives the same blob
        near = largest_blob(mask, min_area=1, near=(slice(max(y - 1, 0), y + h + 2), slice(x, x + w)))
        assert near is not None and np.array_equal(near.mask, blob.mask) and near.box == blob.box
