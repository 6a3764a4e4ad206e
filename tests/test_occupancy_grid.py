import numpy as np
import pytest
from PIL import Image

from navigation.occupancy_grid import MapFormatError, OccupancyGrid
from tests.synthetic import box_room


def test_map_round_trips_through_pgm_and_yaml(tmp_path):
    grid = box_room()
    path = grid.save(tmp_path / "room.yaml")
    loaded = OccupancyGrid.load(path)
    np.testing.assert_array_equal(loaded.data, grid.data)
    assert loaded.resolution_m == grid.resolution_m
    assert loaded.origin_xy_m == grid.origin_xy_m
    # The PGM is a standard image, top row = highest y (map_server convention).
    image = np.asarray(Image.open(tmp_path / "room.pgm"))
    assert image.shape == grid.shape
    np.testing.assert_array_equal(image[::-1] == 0, grid.occupied)
    text = path.read_text()
    for key in ("image: room.pgm", "resolution: 0.05", "negate: 0", "occupied_thresh: 0.65",
                "free_thresh: 0.196"):
        assert key in text


def test_cells_and_points_are_inverse():
    grid = box_room()
    for x, y in ((0.0, 0.0), (1.234, 3.3), (5.9, 0.05)):
        r, c = grid.world_to_cell(x, y)
        cx, cy = grid.cell_to_world(r, c)
        half = grid.resolution_m / 2 + 1e-9
        assert abs(cx - x) <= half and abs(cy - y) <= half
        assert grid.world_to_cell(cx, cy) == (r, c)


@pytest.mark.parametrize(("yaml_text", "message"), [
    ("resolution: 0.05\norigin: [0, 0, 0]\n", "image: is missing"),
    ("image: nope.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n", "the map image is missing"),
    ("image: x.pgm\nresolution: 0.05\norigin: [0, 0, 0.5]\n", "rotated map"),
    ("image: x.pgm\nresolution: 0.05\norigin: [0, 0]\n", "origin: must be [x, y, yaw]"),
    (": : :\n", "not a readable YAML map"),
])
def test_bad_map_files_say_what_is_wrong(tmp_path, yaml_text, message):
    path = tmp_path / "m.yaml"
    path.write_text(yaml_text)
    with pytest.raises(MapFormatError, match=message.replace("[", r"\[").replace("]", r"\]")):
        OccupancyGrid.load(path)


def test_missing_map_file(tmp_path):
    with pytest.raises(MapFormatError, match="no such map file"):
        OccupancyGrid.load(tmp_path / "none.yaml")
