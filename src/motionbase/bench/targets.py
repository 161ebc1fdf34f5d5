"""The benchmark's targets: key -> (description, goal, ``"min"`` | ``"max"`` the value must reach)."""

__all__ = ["TARGETS"]

TARGETS = {
    "noc_single_us": ("single-sample NOC <= 10 us per call", 10.0, "max"),
    "pinocchio_single_vs_peer": ("Pinocchio route within 1.5x of the bare rnea+Jacobian+solve loop",
                                 1.5, "max"),
    "fk_single_us": ("FK single sample (warm) <= 10 us", 10.0, "max"),
    "paper_wall_s": ("motionbase paper < 10 s wall", 10.0, "max"),
    "workspace_grid_poses_per_s": ("workspace: 101^3 grid, IK + every limit + cond >= 1,000,000 poses/s",
                                   1e6, "min"),
    "cueing_step_us": ("cueing: streaming step(f, omega, dt) <= 20 us per call", 20.0, "max"),
    "cueing_offline_x_realtime": ("cueing: an hour of 100 Hz flight, cue + IK + limits >= 1000x real time",
                                  1000.0, "min"),
    "mpc_step_p99_ms": ("cueing: one MPC step (default horizon, 100 Hz) p99 <= 2 ms", 2.0, "max"),
    "mpc_hour_s": ("cueing: an hour of 100 Hz flight by the MPC offline <= 600 s", 600.0, "max"),
    "control_step_us": ("control: ctc update + ideal plant step <= 20 us", 20.0, "max"),
    "control_hydraulic_x_realtime": ("control: hydraulic closed loop (ctc + force loop) >= 20x real time",
                                     20.0, "min"),
    "control_ctc_vs_pid": ("control: RPH, ideal legs, ctc max error >= 10x smaller than pid", 10.0, "min"),
    "control_ctc_vs_pid_payload": ("control: the same with --payload-error 0.3 >= 3x", 3.0, "min"),
    "linearize_rph3_ideal_analytic_vs_fd": ("control: linearize_plant, ideal legs, analytical derivatives "
                                            ">= 5x faster than finite differences", 5.0, "min"),
    "linearize_stewart6_ideal_analytic_vs_fd": ("stewart6: linearize_plant, ideal legs, analytical "
                                                "derivatives >= 5x faster than finite differences",
                                                5.0, "min"),
    "identify_30s_1khz_s": ("identification: 30 s at 1 kHz (rates from the spline) < 2 s", 2.0, "max"),
    "sweep_designs_per_s": ("sweep: 4 manoeuvres x 301 samples + excursions + envelope >= 2,000 designs/s",
                            2000.0, "min"),
    "stewart6_sweep_designs_per_s": ("stewart6: sweep, 4 manoeuvres x 301 samples + excursions + envelope "
                                     ">= 1,000 designs/s (one core)", 1000.0, "min"),
    "batch_forces_samples_per_s": ("batch leg forces >= 8,000,000 samples/s (one core)", 8e6, "min"),
    "stewart6_batch_forces_samples_per_s": ("stewart6: batch leg forces >= 5,000,000 samples/s (one core)",
                                            5e6, "min"),
    "batch_forces_vs_bare_mj_inverse": ("batch leg forces >= 50x a bare mj_inverse call per sample",
                                        50.0, "min"),
    "sweep_scaling_2_workers": ("sweep: 2 local workers >= 1.7x one worker", 1.7, "min"),
    "live_500_jitter_p99_ms": ("live at 500 Hz: output-interval jitter p99 <= 0.5 ms", 0.5, "max"),
    "live_500_jitter_max_ms": ("live at 500 Hz: output-interval jitter max <= 2 ms", 2.0, "max"),
    "live_500_latency_p99_ms": ("live at 500 Hz: packet-to-command latency p99 <= 2.5 ms (a tick + 0.5)",
                                2.5, "max"),
    "live_500_work_p99_us": ("live at 500 Hz: loop work per tick p99 <= 100 us", 100.0, "max"),
    "live_1000_jitter_p99_ms": ("live at 1 kHz: output-interval jitter p99 <= 0.5 ms", 0.5, "max"),
    "live_1000_jitter_max_ms": ("live at 1 kHz: output-interval jitter max <= 2 ms", 2.0, "max"),
    "live_1000_latency_p99_ms": ("live at 1 kHz: packet-to-command latency p99 <= 1.5 ms (a tick + 0.5)",
                                 1.5, "max"),
    "live_1000_work_p99_us": ("live at 1 kHz: loop work per tick p99 <= 100 us", 100.0, "max"),
}

