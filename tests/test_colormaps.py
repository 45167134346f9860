import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pile_drake.visualization import colormaps  # noqa: E402


def test_pile_images_colour_from_white_to_dark_orange():
    c = colormaps.image_colors(np.array([0.0, 0.3, 1.0, 1.5]))
    assert np.all(c[0] > 0.9) and c[0].sum() > c[1].sum()  # empty is (near) white
    assert c[1][2] < c[0][2] and c[2][2] < c[1][2]  # more carrot, less blue
    assert np.allclose(c[3], c[2])  # over-full predictions clip to the full colour


def test_differences_are_red_where_there_is_more_and_blue_where_less():
    d = colormaps.difference_colors(np.array([-1.0, 0.0, 1.0]), 1.0)
    assert d[0][2] > d[0][0] and d[2][0] > d[2][2] and np.all(d[1] > 0.9)


def test_distance_maps_run_from_the_target_outwards():
    D = colormaps.distance_colors(np.array([0.0, 0.5, 1.0]))
    assert D.shape == (3, 3) and D[0].sum() < D[2].sum()


def test_meshcat_panels_and_png_figures_colour_an_image_alike():
    """The Meshcat panel colours of an image are the pixels matplotlib's imshow writes for
    it in the figures (same map, same range)."""
    image = np.linspace(0.0, 1.0, 64).reshape(8, 8)
    fig = plt.figure(figsize=(1, 1), dpi=8)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.axis("off")
    ax.imshow(image, cmap=colormaps.IMAGE, vmin=0, vmax=1, interpolation="nearest")
    fig.canvas.draw()
    drawn = np.asarray(fig.canvas.buffer_rgba())[..., :3] / 255.0
    plt.close(fig)
    assert drawn.shape == (8, 8, 3)
    np.testing.assert_allclose(drawn, colormaps.image_colors(image), atol=1 / 255 + 1e-9)
