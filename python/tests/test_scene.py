"""catoptric.Scene, compare and project_to_image: the render command's EXRs bit for bit, the
report's metrics.json, the renderers' own projection, and the messages bad input gets."""

import json
import subprocess

import numpy as np
import pytest

import catoptric
from test_reflect import ROOT, cli_binary, jacobian, seeded_points

OpenEXR = pytest.importorskip("OpenEXR", reason="pip install OpenEXR: the EXR comparison did not run")


def exr(path):
    with OpenEXR.File(str(path)) as f:
        return f.channels()["RGB"].pixels


@pytest.mark.parametrize("scene", ["toy_room", "hard/hyperbolic_catadioptric"])
@pytest.mark.parametrize("method", ["forward", "reference"])
def test_render_equals_the_cli_exrs_bit_for_bit(tmp_path, scene, method):
    path = ROOT / "scenes" / f"{scene}.toml"
    subprocess.run(
        [str(cli_binary()), "render", str(path), "--method", method, "--frames", "0..1",
         "--out", str(tmp_path)] + (["--device", "cpu"] if method == "forward" else []),
        check=True, capture_output=True,
    )
    d = tmp_path / method / "frame_0000"
    f = catoptric.Scene.load(path).render(method, 0)
    np.testing.assert_array_equal(exr(d / "rgb.exr"), f["rgb"])
    ids = exr(d / "object_id.exr")
    np.testing.assert_array_equal(ids[..., 0], f["object_id"].astype(np.float32))
    np.testing.assert_array_equal(ids[..., 1], f["mask"].astype(np.float32))
    for key in ["source_point", "reflection_point"]:
        np.testing.assert_array_equal(exr(d / f"{key}.exr"), f[key].astype(np.float32))
    if method == "forward":
        np.testing.assert_array_equal(exr(d / "predicted_error_px.exr")[..., 0], f["predicted_error_px"])
        assert f["mask"].sum() > 1000
    else:
        assert np.isnan(f["predicted_error_px"]).all()


def test_compare_equals_the_reports_metrics(tmp_path):
    path = ROOT / "scenes" / "hard" / "on_axis.toml"
    subprocess.run(
        [str(cli_binary()), "report", str(path), "--repeats", "1", "--levels", "2", "--targets", "0.5",
         "--path-frames", "2", "--cpvv-frames", "2", "--device", "cpu", "--out", str(tmp_path)],
        check=True, capture_output=True,
    )
    want = json.loads((tmp_path / "on_axis" / "metrics.json").read_text())["metrics"]
    scene = catoptric.Scene.load(path)
    reference = scene.render("reference")
    assert catoptric.compare(scene.render("forward", cpvv=False), reference) == want["main"]
    painter = scene.render("forward", cpvv=False, occlusion="painter")
    assert catoptric.compare(painter, reference) == want["painter"]


def test_project_to_image_is_the_renderers_projection_with_its_jacobian():
    scene = catoptric.Scene.load(ROOT / "scenes" / "toy_room.toml")
    cam, mirror = scene.camera(0), scene.mirror
    points = seeded_points(300, 4, ((-1.5, -1.5, 0.0), (1.5, 1.5, 1.5)))
    out = catoptric.project_to_image(points, cam, mirror)
    assert out["pixels"].shape == out["R"].shape[:-1] + (2,)
    seen = np.flatnonzero(out["count"] > 0)
    assert len(seen) > 50
    h = 1e-6
    for i in seen:
        for k in range(out["count"][i]):
            px, py, depth = cam.project(out["R"][i, k])
            assert out["pixels"][i, k].tolist() == pytest.approx([px, py], abs=1e-9)
        if out["count"][i] != 1 or out["predicted_error"][i, 0] > 1e-13:
            continue
        fd = jacobian(lambda p: catoptric.project_to_image(p[None, :], cam, mirror)["pixels"][0, 0], points[i], h)
        exact = out["dpixels_dP"][i, 0]
        assert np.linalg.norm(exact - fd) <= 1e-5 * np.linalg.norm(exact)
    w, hgt = cam.resolution
    px, py = out["pixels"][..., 0], out["pixels"][..., 1]
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(out["in_image"], (px >= 0) & (px < w) & (py >= 0) & (py < hgt))


def test_scene_bad_input_raises_with_the_clis_message(tmp_path):
    bad = tmp_path / "bad.toml"
    text = (ROOT / "scenes" / "toy_room.toml").read_text().replace("fov_y_deg = 45", "fov_y_deg = 200", 1)
    assert text != (ROOT / "scenes" / "toy_room.toml").read_text()
    bad.write_text(text)
    with pytest.raises(ValueError, match=r"bad\.toml:\d+.*fov_y_deg"):
        catoptric.Scene.load(bad)
    with pytest.raises(ValueError, match="cannot read the scene file"):
        catoptric.Scene.load(tmp_path / "missing.toml")
    scene = catoptric.Scene.load(ROOT / "scenes" / "hard" / "on_axis.toml")
    with pytest.raises(ValueError, match='method="raytrace"'):
        scene.render("raytrace")
    with pytest.raises(ValueError, match="frame=99: the scene has"):
        scene.render("forward", 99)
    with pytest.raises(ValueError, match='occlusion="zbuffer"'):
        scene.render("forward", occlusion="zbuffer")
    with pytest.raises(ValueError, match="spp=0"):
        scene.render("reference", spp=0)
    with pytest.raises(ValueError, match="camera.fov_y_deg must be between 0 and 180"):
        catoptric.Camera((0, 0, 3), (0, 0, 0), up=(0, 1, 0), fov_y_deg=180)
    with pytest.raises(ValueError, match="camera.up is zero or parallel"):
        catoptric.Camera((0, 0, 3), (0, 0, 0))
    f = scene.render("reference")
    with pytest.raises(ValueError, match="rgb has shape"):
        catoptric.compare(f, {**f, "rgb": f["rgb"][:10]})
    with pytest.raises(ValueError, match='has no "scene"'):
        catoptric.compare({k: v for k, v in f.items() if k != "scene"}, f)
