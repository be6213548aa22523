"""The render effect's image files: our PNG encoder reads back exactly (Pillow decodes it), and the
streaming GIF writer's frames read back in order."""

import io

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from gpm_fields.viz import images


def _decode(data: bytes) -> np.ndarray:
    from PIL import Image

    with Image.open(io.BytesIO(data)) as image:
        image.load()
        return np.asarray(image)


@settings(max_examples=60, deadline=None)
@given(
    arrays(
        np.uint8,
        st.tuples(st.integers(1, 40), st.integers(1, 40), st.sampled_from([3, 4])),
        elements=st.integers(0, 255),
    )
)
def test_png_reads_back_exactly(image):
    back = _decode(images.png_bytes(image))
    assert back.shape == image.shape
    np.testing.assert_array_equal(back, image)


def test_png_of_a_rendered_frame_size_reads_back_and_stays_small(tmp_path):
    # A frame of flat areas and sharp edges, 1280×720 like the default render.
    image = np.zeros((720, 1280, 3), np.uint8) + np.array([32, 36, 42], np.uint8)
    yy, xx = np.mgrid[:720, :1280]
    ball = (xx - 540) ** 2 + (yy - 330) ** 2 < 250**2
    image[ball] = (np.stack([xx, yy, xx + yy], -1)[ball] % 256).astype(np.uint8)
    images.write_png(tmp_path / "f.png", image)
    np.testing.assert_array_equal(images.read_png(tmp_path / "f.png"), image)
    assert (tmp_path / "f.png").stat().st_size < image.nbytes / 10
    assert (tmp_path / "f.png").read_bytes()[:8] == images.PNG_SIGNATURE


@pytest.mark.parametrize(
    "bad", [np.zeros((4, 4), np.uint8), np.zeros((4, 4, 3), np.float32), np.zeros((0, 4, 3), np.uint8)]
)
def test_png_refuses_what_is_not_an_rgb_image(bad):
    with pytest.raises(ValueError, match="uint8 image"):
        images.png_bytes(bad)


def test_gif_writer_streams_frames_that_read_back(tmp_path):
    import imageio.v3 as iio

    rng = np.random.default_rng(1)
    frames = [np.zeros((30, 40, 3), np.uint8) + np.uint8(i * 40) for i in range(5)]
    frames[2][5:10, 5:20] = rng.integers(0, 255, (5, 15, 3), dtype=np.uint8)
    images.write_gif(tmp_path / "a.gif", iter(frames), fps=5)
    back = iio.imread(tmp_path / "a.gif", index=None)
    assert back.shape[:3] == (5, 30, 40)
    for got, want in zip(back, frames):
        assert np.abs(got[..., :3].astype(int) - want).mean() < 3  # 256 colours per frame
    meta = iio.immeta(tmp_path / "a.gif")
    assert meta.get("loop") == 0 and meta.get("duration") == 200


def test_gif_writer_refuses_frames_of_another_size(tmp_path):
    with images.GifWriter(tmp_path / "b.gif", 100) as writer:
        writer.append(np.zeros((8, 8, 3), np.uint8))
        with pytest.raises(ValueError, match="frame 9×8 px"):
            writer.append(np.zeros((8, 9, 3), np.uint8))
