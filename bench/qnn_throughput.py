"""Throughput of the QNN simulator against PennyLane on the same circuits, side by side in one run.

Circuits (shapes from the profile's actor/critic sections and env dims):
  ref4x3  the issue's reference: 4 qubits, 3 layers of RX encoding, U3 per qubit, CNOT ring, <Z> each
  actor   the QuantumActor (default: 4 qubits, 6 blocks with CU3 ring, 5 observables, input 7)
  critic  the QuantumCritic (default: 4 qubits, 50 blocks with CU3 ring, <Z0>, input 200)
Simulators, forward (fwd) and forward+backward of sum(outputs) w.r.t. the weights (f+b):
  native      this package's native C kernel (qmacn_ros/quantum/native; ``kernel: native``, the default
              where gcc builds it): gate by gate, LANES samples at a time, adjoint backward
  fused       this package's fused torch engine (``kernel: torch``), autograd (for circuits of >= 12
              blocks, i.e. the critic, with the hand-written backward of qmacn_ros/quantum/fused_adjoint.py)
  fused-plain the same fused engine differentiated by autograd through plain torch ops (adjoint=False;
              the default before fused_adjoint.py), measured side by side
  numpy1      (B = 1 forward only) the numpy single-input path over the same cached block matrices
              (``expectations_numpy``, the fleet agents' inference; qmacn_ros/quantum/fast.py)
  fused-ps    this package's fused engine, parameter-shift gradient
  gates       this package's gate-by-gate engine (circuit.reference_probabilities; "before" fusing)
  pl-dq       PennyLane default.qubit, torch interface, backprop, parameter broadcasting
  pl-dq-ps    PennyLane default.qubit, torch interface, parameter-shift, broadcasting
  pl-lq-adj   PennyLane lightning.qubit, adjoint differentiation (tapes split per sample)
              (for these two, CU3 is written as CP(phi) CRY(theta) CP(lambda): PennyLane has no
              shift rule or generator for qml.ctrl(U3))
  floor       FLOP count of a minimal statevector simulation / this machine's float32 GEMM rate
B = 1, 32, 1024; one thread for every simulator (torch threads and OMP_NUM_THREADS = 1); times are the
process CPU time per call (robust against other load on a shared machine), median of the repeats
within a time budget. fused fwd is the inference path (no_grad, block matrices cached while the
weights do not change); fused fwd1 is the first forward after a weight update (matrices rebuilt).
Expensive PennyLane combinations are skipped where noted (recorded as null with a reason).
"stacked": the critics of R = 20 runs in one QuantumStack call (R x 32 samples), fwd+bwd, native,
fused and fused-plain, with the floor of R x 32 samples, and one critic with R x 32 samples for comparison.
"rounds": one CTDE update round (BatchedLearner.update, Algorithm 1 lines 13-17 for every UAV) of R = 1
and R = 20 runs at |B| = 32 on the native kernel, the actors stepped one UAV at a time (per_agent, the
path before issue 27) and as one fused stack (after), interleaved in one process, with the round's FLOP
floor (per UAV: critic fwd+bwd and V(s') of |B| samples, actor fwd+bwd, per run). "at_32_and_1024"
prints the native fwd+bwd / floor ratios at B = 32 and B = 1024 side by side with the rounds'.
Prints a table and writes bench/results/qnn_throughput.json (with versions).

    python bench/qnn_throughput.py [--config config/default.yaml] [--budget 0.5] [--quick | --native-only]
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np
import torch

from qmacn_ros.quantum import QNNConfig, QuantumActor, QuantumCritic
from qmacn_ros.quantum.circuit import Ansatz, reference_probabilities
from qmacn_ros.quantum.fused import FusedCircuit
from qmacn_ros.quantum.networks import QuantumNetwork
from qmacn_ros.quantum.stacked import QuantumStack
from qmacn_ros.schema import load_section

BATCHES = (1, 32, 1024)


def timed(fn: Callable[[], object], budget: float, max_reps: int = 200) -> tuple[float, int]:
    """Median seconds of fn() over repeats filling ``budget`` seconds (>= 3 unless one run is slow)."""
    fn()  # warm-up
    times: list[float] = []
    start = time.process_time()
    while len(times) < max_reps:
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
        if time.process_time() - start > budget and (len(times) >= 3 or times[0] > budget):
            break
    return statistics.median(times), len(times)


# --- PennyLane: the same circuit ---------------------------------------------------------------------
def pennylane_qnode(ansatz: Ansatz, device: str, diff_method: str):
    import pennylane as qml

    n = ansatz.qubits
    enc = {"rx": qml.RX, "ry": qml.RY, "rz": qml.RZ}[ansatz.encoding]

    @qml.qnode(qml.device(device, wires=n), interface="torch", diff_method=diff_method)
    def circuit(w, angles):
        if ansatz.encoding == "rz":
            for j in range(n):
                qml.Hadamard(j)
        for k in range(ansatz.blocks):
            for j in range(n):
                enc(angles[..., k % ansatz.chunks, j], wires=j)
            for j in range(n):
                qml.U3(w[k, j, 0], w[k, j, 1], w[k, j, 2], wires=j)
            for i, (c, t) in enumerate(ansatz.pairs):
                if ansatz.entangler == "cu3" and diff_method == "backprop":
                    qml.ctrl(qml.U3(w[k, n + i, 0], w[k, n + i, 1], w[k, n + i, 2], wires=t), control=c)
                elif ansatz.entangler == "cu3":
                    # C(U3) has no shift rule/generator in PennyLane: CU3 = CP(phi) CRY(theta) CP(lambda)
                    qml.ControlledPhaseShift(w[k, n + i, 2], wires=[c, t])
                    qml.CRY(w[k, n + i, 0], wires=[c, t])
                    qml.ControlledPhaseShift(w[k, n + i, 1], wires=[c, t])
                elif ansatz.entangler == "cnot":
                    qml.CNOT([c, t])
                else:
                    qml.CZ([c, t])
        return [qml.expval(qml.prod(*[qml.PauliZ(q) for q in obs])) for obs in ansatz.observables]

    return circuit


def pennylane_fn(net: QuantumNetwork, x: torch.Tensor, device: str, diff: str, backward: bool):
    qnode = pennylane_qnode(net.ansatz, device, diff)
    dtype = torch.float64
    w = net.weights.detach().to(dtype).clone().requires_grad_(backward)
    angles = net.ansatz.chunked_angles(x.to(dtype), net.config.input_scale)

    def run() -> None:
        out = qnode(w, angles)
        total = sum(o.sum() for o in out) if isinstance(out, (list, tuple)) else out.sum()
        if backward:
            w.grad = None
            total.backward()

    return run


# --- this package ------------------------------------------------------------------------------------
def ours_fn(net: QuantumNetwork, x: torch.Tensor, backward: bool, rebuild: bool = False):
    def run() -> None:
        if rebuild:
            with torch.no_grad():
                net.weights.add_(0.0)  # a weight update: invalidates the cached block matrices
                net(x)
        elif backward:
            net.zero_grad()
            net(x).sum().backward()
        else:
            with torch.no_grad():
                net(x)

    return run


def plain_copy(net: QuantumNetwork) -> QuantumNetwork:
    """The same network (same weights) on the fused engine without the hand-written backward."""
    twin = copy.deepcopy(net)
    twin.fused = FusedCircuit(twin.ansatz, twin.complex_dtype, adjoint=False)
    return twin


def on_kernel(cfg: QNNConfig, kernel: str) -> QNNConfig:
    return dataclasses.replace(cfg, kernel=kernel)


def native_copy(net: QuantumNetwork, make: Callable[[QNNConfig], QuantumNetwork]) -> QuantumNetwork:
    """The same network (same weights) on the native kernel."""
    twin = make(on_kernel(net.config, "native"))
    twin.load_state_dict(net.state_dict())
    return twin


def stacked_rows(make: Callable[[QNNConfig], QuantumNetwork], cfg: QNNConfig, rate: float, budget: float,
                 runs: int = 20, batch: int = 32) -> dict:
    """fwd+bwd of ``runs`` critics in one QuantumStack call, native, fused and fused-plain, and the floor."""
    nets = [make(on_kernel(cfg, "torch")) for _ in range(runs)]
    plain = [plain_copy(n) for n in nets]
    native = [native_copy(n, make) for n in nets]
    x = torch.rand(runs, batch, nets[0].input_dim) * 2 - 1

    def fb(members: list[QuantumNetwork]):
        stack = QuantumStack(members)

        def run() -> None:
            for n in members:
                n.zero_grad()
            stack(x).sum().backward()

        return run

    row = {"circuit": "critic-stack", "runs": runs, "batch_per_run": batch,
           "floor_fb_s": 3 * flops_forward(nets[0].ansatz, runs * batch) / rate}
    row["native_fb_s"], _ = timed(fb(native), budget)
    row["fused_fb_s"], _ = timed(fb(nets), budget)
    row["fused-plain_fb_s"], _ = timed(fb(plain), budget)
    flat = x.reshape(runs * batch, -1)
    row["single_native_fb_s"], _ = timed(ours_fn(native[0], flat, True), budget)
    row["single_fused_fb_s"], _ = timed(ours_fn(nets[0], flat, True), budget)
    row["single_fused-plain_fb_s"], _ = timed(ours_fn(plain[0], flat, True), budget)
    return row


def round_rows(config_path: str, rate: float, budget: float,
               runs_list: tuple[int, ...] = (1, 20)) -> list[dict]:
    """ms per update round (native kernel, |B| = 32), per-agent vs fused actors, and the round's floor."""
    from qmacn_ros.env import EnvConfig, MobileAccessEnv
    from qmacn_ros.learning.batched import BatchedLearner
    from qmacn_ros.learning.config import TrainingConfig
    from qmacn_ros.learning.ctde import CTDELearner
    from qmacn_ros.learning.replay import Batch

    env = MobileAccessEnv(load_section(config_path, "env", EnvConfig))
    actor_cfg = on_kernel(load_section(config_path, "actor", QNNConfig), "native")
    critic_cfg = on_kernel(load_section(config_path, "critic", QNNConfig), "native")
    tc = dataclasses.replace(load_section(config_path, "training", TrainingConfig), reward_scale=1.0)
    m, n, obs, state = env.n_uavs, tc.batch_size, env.obs_dim, env.state_dim
    rows = []
    for runs in runs_list:
        learners = [CTDELearner([QuantumActor(actor_cfg, obs, env.n_actions) for _ in range(m)],
                                QuantumCritic(critic_cfg, state), tc) for _ in range(runs)]
        batches = [Batch(torch.rand(runs, n, state), torch.rand(runs, n, m, obs) * 2 - 1,
                         torch.randint(0, env.n_actions, (runs, n, m)), torch.rand(runs, n),
                         torch.rand(runs, n, state), torch.rand(runs, n, m, obs),
                         torch.zeros(runs, n, dtype=torch.bool)) for _ in range(m)]
        actor, critic = learners[0].actors[0], learners[0].critic
        per_run = m * (4 * flops_forward(critic.ansatz, n) + 3 * flops_forward(actor.ansatz, n))
        row = {"runs": runs, "uavs": m, "batch": n, "floor_s": runs * per_run / rate}
        paths = {"per_agent": BatchedLearner(learners, fuse_actors=False),
                 "fused": BatchedLearner(learners, fuse_actors=True)}
        for _ in range(2):  # interleaved: before, after, before, after; the faster of each
            for name, learner in paths.items():
                t, _ = timed(lambda learner=learner, b=batches: learner.update(b), budget, max_reps=50)
                row[f"{name}_s"] = min(t, row.get(f"{name}_s", t))
        rows.append(row)
    return rows


def numpy_fn(net: QuantumNetwork, x: torch.Tensor):
    """The numpy single-input path (``expectations_numpy``, what the fleet's agents call), B = 1."""
    one = x[0].numpy()

    def run() -> None:
        net.expectations_numpy(one)

    return run


def gates_fn(net: QuantumNetwork, x: torch.Tensor, backward: bool):
    w = net.weights
    angles = net.ansatz.chunked_angles(x, net.config.input_scale)

    def run() -> None:
        with torch.set_grad_enabled(backward):
            out = reference_probabilities(net.ansatz, w, angles, net.complex_dtype) @ net.table
            if backward:
                w.grad = None
                out.sum().backward()

    return run


# --- FLOP floor --------------------------------------------------------------------------------------
def flops_forward(a: Ansatz, batch: int) -> int:
    """Real FLOPs of a minimal complex statevector pass: 14 d per 1-qubit gate (d/2 complex 2x2
    mat-vecs), 7 d per controlled gate (half the amplitudes), 0 for CNOT/CZ (permutation/sign),
    3 d for |psi|^2 and 2 d per observable."""
    d = 2**a.qubits
    one_q = a.blocks * 2 * a.qubits + (a.qubits if a.encoding == "rz" else 0)
    ctrl = a.blocks * len(a.pairs) if a.entangler == "cu3" else 0
    return batch * (14 * d * one_q + 7 * d * ctrl + 3 * d + 2 * d * len(a.observables))


def gemm_rate() -> float:
    """float32 FLOP/s of a 512x512 matrix product on one thread (an optimistic peak)."""
    a, b = torch.rand(512, 512), torch.rand(512, 512)
    t, _ = timed(lambda: a @ b, 0.2)
    return 2 * 512**3 / t


# --- main --------------------------------------------------------------------------------------------
def build_circuits(config_path: str) -> dict[str, tuple[Callable[[QNNConfig], QuantumNetwork], QNNConfig]]:
    from qmacn_ros.env import EnvConfig, MobileAccessEnv

    env = MobileAccessEnv(load_section(config_path, "env", EnvConfig))
    actor = load_section(config_path, "actor", QNNConfig)
    critic = load_section(config_path, "critic", QNNConfig)
    ref = QNNConfig(qubits=4, layers=3, encoding="rx", entangler="cnot")
    return {
        "ref4x3": (lambda c: QuantumActor(c, 4, 4), ref),
        "actor": (lambda c: QuantumActor(c, env.obs_dim, env.n_actions), actor),
        "critic": (lambda c: QuantumCritic(c, env.state_dim), critic),
    }


SKIP = {
    # (simulator, circuit, batch) -> reason
    ("pl-dq-ps", "critic", 1): "1200 parameters x 2-4 shifted broadcast tapes: minutes",
    ("pl-dq-ps", "critic", 32): "1200 parameters x 2-4 shifted broadcast tapes: minutes",
    ("pl-dq-ps", "critic", 1024): "1200 parameters x 2-4 shifted broadcast tapes: minutes",
    ("pl-dq-ps", "actor", 1024): "over the time budget of this bench",
    ("pl-lq-adj", "critic", 1024): "1024 tapes of 600 gates: over the time budget",
    ("pl-lq-adj", "actor", 1024): "1024 tapes: over the time budget",
}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--config", default=str(Path(__file__).resolve().parents[1] / "config" / "default.yaml"))
    p.add_argument("--budget", type=float, default=0.5, help="seconds per measurement")
    p.add_argument("--quick", action="store_true", help="only native, fused, gates and pl-dq")
    p.add_argument("--native-only", action="store_true",
                   help="only the native kernel's rows and the update rounds (no stacked row)")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "qnn_throughput.json"))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    torch.manual_seed(0)
    rate = gemm_rate()
    import pennylane as qml

    sims = ["native", "fused", "fused-plain", "fused-ps", "gates", "pl-dq", "pl-dq-ps", "pl-lq-adj"]
    if args.quick:
        sims = ["native", "fused", "fused-plain", "gates", "pl-dq"]
    if args.native_only:
        sims = ["native"]
    rows = []
    for cname, (make, cfg) in build_circuits(args.config).items():
        net = make(on_kernel(cfg, "torch"))
        net_ps = make(QNNConfig(**{**net.config.__dict__, "gradient": "parameter_shift"}))
        net_ps.load_state_dict(net.state_dict())
        net_plain = plain_copy(net)
        net_native = native_copy(net, make)
        for batch in BATCHES:
            x = torch.rand(batch, net.input_dim) * 2 - 1
            flops = flops_forward(net.ansatz, batch)
            row = {"circuit": cname, "batch": batch, "architecture": net.architecture(),
                   "parameters": net.num_parameters(), "floor_fwd_s": flops / rate,
                   "floor_fb_s": 3 * flops / rate}
            for sim in sims:
                reason = SKIP.get((sim, cname, batch))
                for mode, backward in (("fwd", False), ("fb", True)):
                    key = f"{sim}_{mode}_s"
                    if sim.endswith(("-ps", "-adj")) and not backward:
                        continue  # forward is the same simulator as its backprop sibling
                    if reason:
                        row[key] = None
                        row[f"{sim}_skipped"] = reason
                        continue
                    if sim == "native":
                        fn = ours_fn(net_native, x, backward)
                    elif sim == "fused":
                        fn = ours_fn(net, x, backward)
                        if not backward:
                            row["fused_fwd1_s"], _ = timed(ours_fn(net, x, False, rebuild=True), args.budget)
                        if not backward and batch == 1:
                            row["numpy1_fwd_s"], _ = timed(numpy_fn(net, x), args.budget, max_reps=2000)
                    elif sim == "fused-plain":
                        fn = ours_fn(net_plain, x, backward)
                    elif sim == "fused-ps":
                        fn = ours_fn(net_ps, x, backward)
                    elif sim == "gates":
                        fn = gates_fn(net, x, backward)
                    elif sim == "pl-dq":
                        fn = pennylane_fn(net, x, "default.qubit", "backprop", backward)
                    elif sim == "pl-dq-ps":
                        fn = pennylane_fn(net, x, "default.qubit", "parameter-shift", backward)
                    else:
                        fn = pennylane_fn(net, x, "lightning.qubit", "adjoint", backward)
                    row[key], row[f"{sim}_{mode}_reps"] = timed(fn, args.budget)
            rows.append(row)
            print_row(row, sims)
            sys.stdout.flush()
    stacked = {}
    if not args.native_only:
        make, cfg = build_circuits(args.config)["critic"]
        stacked = stacked_rows(make, cfg, rate, args.budget)
        print("\ncritic fwd+bwd, ms: " + ", ".join(f"{k[:-2]} {v * 1e3:.3g}" for k, v in stacked.items()
                                                  if k.endswith("_s")))
    rounds = round_rows(args.config, rate, args.budget)
    side = side_by_side(rows, rounds)
    print("\nnative fwd+bwd / FLOP floor:")
    for key, value in side.items():
        print(f"  {key:40s} {value:.3g}x")
    from importlib.metadata import version

    result = {
        "bench": "qnn_throughput",
        "date_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "processor": platform.processor(),
                    "torch_threads": torch.get_num_threads(), "gemm_float32_flops": rate},
        "versions": {"python": platform.python_version(), "torch": torch.__version__,
                     "numpy": np.__version__, "pennylane": qml.__version__,
                     "pennylane_lightning": version("pennylane_lightning")},
        "notes": "process CPU seconds per call (median), one thread; 'speedup' = pl-dq / fused (fwd: "
                 "pl-dq fwd / fused fwd1, i.e. both building the circuit); TorchQuantum not installed "
                 "(its metadata would replace the pinned torch); native = the C kernel (kernel: native); "
                 "fused = the torch engine (kernel: torch); fused-plain = the fused engine without "
                 "the hand-written backward (FusedCircuit(adjoint=False)); vs_floor = fb time / floor_fb",
        "rows": rows,
        "stacked": stacked,
        "rounds": rounds,
        "at_32_and_1024": side,
        "vs_floor": [{"circuit": r["circuit"], "batch": r.get("batch", r.get("runs")),
                      "native_fb": r["native_fb_s"] / r["floor_fb_s"],
                      "fused_fb": r["fused_fb_s"] / r["floor_fb_s"],
                      "fused-plain_fb": r["fused-plain_fb_s"] / r["floor_fb_s"]}
                     for r in [*rows, stacked] if r.get("fused-plain_fb_s") and r.get("native_fb_s")],
        "speedup": [{"circuit": r["circuit"], "batch": r["batch"],
                     "fwd": r.get("pl-dq_fwd_s", 0) / r["fused_fwd1_s"],
                     "fb": r.get("pl-dq_fb_s", 0) / r["fused_fb_s"]} for r in rows if r.get("pl-dq_fb_s")],
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwrote {args.out}")
    return 0


def side_by_side(rows: list[dict], rounds: list[dict]) -> dict[str, float]:
    """native fwd+bwd / floor of the actor and critic at B = 32 and 1024, and of the update rounds."""
    out = {f"{r['circuit']} B={r['batch']}": r["native_fb_s"] / r["floor_fb_s"]
           for r in rows if r["circuit"] in ("actor", "critic") and r["batch"] in (32, 1024)}
    for r in rounds:
        for path in ("per_agent", "fused"):
            out[f"round R={r['runs']} M={r['uavs']} |B|={r['batch']} {path}"] = r[f"{path}_s"] / r["floor_s"]
    return out


_HEADER_DONE = False


def _ms(v: float | None) -> str:
    return "skip" if v is None else f"{v * 1e3:.3g}"


def print_row(row: dict, sims: list[str]) -> None:
    global _HEADER_DONE
    cols = ["native_fwd", "native_fb", "fused_fwd", "numpy1_fwd", "fused_fwd1", "fused_fb",
            "fused-plain_fwd", "fused-plain_fb",
            "fused-ps_fb", "gates_fwd", "gates_fb",
            "pl-dq_fwd", "pl-dq_fb", "pl-dq-ps_fb", "pl-lq-adj_fb", "floor_fwd", "floor_fb"]
    cols = [c for c in cols if c.rsplit("_", 1)[0] in sims or c.startswith(("floor", "fused_fwd1", "numpy1"))]
    if not _HEADER_DONE:
        print(f"{'circuit':8} {'B':>5} {'params':>6} " + " ".join(f"{c:>12}" for c in cols)
              + f" {'dq/fused fb':>12}")
        print("(milliseconds per call)")
        _HEADER_DONE = True
    ratio = row.get("pl-dq_fb_s") and row["pl-dq_fb_s"] / row["fused_fb_s"]
    print(f"{row['circuit']:8} {row['batch']:>5} {row['parameters']:>6} "
          + " ".join(f"{_ms(row.get(c + '_s')):>12}" for c in cols)
          + f" {f'{ratio:.1f}x' if ratio else '-':>12}")


if __name__ == "__main__":
    sys.exit(main())
