"""Open3D, the peer of `linematch bench inspect` (nodes/src/cli/bench_inspect.rs):
point-to-plane ICP and closest-point distances on the same scan and CAD, timed
the same way (the minimum of RUNS runs).

    python inspect_open3d.py CAD.ply SCAN.ply JOB.json OUT_DISTANCES.f64

JOB.json: {"runs", "guess" and "truth" (4x4 reference_from_scan, row by row),
"aligned" (our ICP's result, 4x4), "max_points" (the ICP subsample, every k-th
point as ours), "gate_m" (correspondence distance)}. Prints one JSON line: the
timings and results; writes the unsigned distance of every scan point (metres,
float64 little-endian) after the `aligned` pose.
"""

import json
import sys
import time

import numpy as np
import open3d as o3d


def best_of(runs, f):
    times, out = [], None
    for _ in range(max(1, runs)):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return out, min(times), sorted(times)[len(times) // 2]


def main():
    cad_path, scan_path, job_path, out_path = sys.argv[1:5]
    job = json.load(open(job_path))
    runs = int(job["runs"])
    cad = o3d.io.read_triangle_mesh(cad_path)
    scan = np.asarray(o3d.io.read_point_cloud(scan_path).points)
    guess = np.array(job["guess"])
    truth = np.array(job["truth"])
    aligned = np.array(job["aligned"])
    step = max(1, -(-len(scan) // int(job["max_points"])))
    sub = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(scan[::step]))

    # The target of point-to-plane ICP: the CAD's vertices with its faces'
    # normals (as a BVH build is ours, this preparation is timed apart).
    def target():
        m = o3d.geometry.TriangleMesh(cad)
        m.compute_triangle_normals()
        pc = m.sample_points_uniformly(number_of_points=len(scan), use_triangle_normal=True)
        return pc

    tgt, t_min, t_med = best_of(runs, target)
    crit = o3d.pipelines.registration.ICPConvergenceCriteria(
        relative_fitness=1e-9, relative_rmse=1e-9, max_iteration=60
    )
    est = o3d.pipelines.registration.TransformationEstimationPointToPlane()
    icp, i_min, i_med = best_of(
        runs,
        lambda: o3d.pipelines.registration.registration_icp(
            sub, tgt, float(job["gate_m"]), guess, est, crit
        ),
    )
    probe = scan[::97]
    homog = np.c_[probe, np.ones(len(probe))]
    err = np.linalg.norm((homog @ icp.transformation.T - homog @ truth.T)[:, :3], axis=1).max()

    def scene():
        s = o3d.t.geometry.RaycastingScene()
        s.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(cad))
        # The BVH is built on the first query.
        s.compute_distance(o3d.core.Tensor(np.zeros((1, 3), np.float32)))
        return s

    sc, s_min, s_med = best_of(runs, scene)
    pts = (np.c_[scan, np.ones(len(scan))] @ aligned.T)[:, :3]
    q = o3d.core.Tensor(pts.astype(np.float32))
    dist, d_min, d_med = best_of(runs, lambda: sc.compute_distance(q).numpy())
    dist.astype("<f8").tofile(out_path)
    print(
        json.dumps(
            {
                "open3d": o3d.__version__,
                "target_s": [t_min, t_med],
                "icp_s": [i_min, i_med],
                "icp_points": len(sub.points),
                "icp_fitness": icp.fitness,
                "icp_rmse_mm": icp.inlier_rmse * 1e3,
                "icp_max_point_error_mm": float(err) * 1e3,
                "scene_build_s": [s_min, s_med],
                "distance_s": [d_min, d_med],
            }
        )
    )


if __name__ == "__main__":
    main()
