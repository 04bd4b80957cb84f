#!/usr/bin/python3
"""PyTorch baseline for bench_trainer: the same 55-128-128-10 MLP (ReLU, sigmoid outputs through BCEWithLogits),
Adam(W), batch 256, on T threads; prints samples/s of the training steps (forward, backward, update) over one epoch
of 65,536 samples (of which 90% train, as in bench_trainer). Debian's python3-torch (CPU).

    /usr/bin/python3 bench/trainer/torch_train.py --threads 2
"""
import argparse
import time

import torch


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--samples", type=int, default=int(65536 * 10 / 8 * 0.9))
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(1)
    x = torch.randn(a.samples, 55)
    y = (torch.rand(a.samples, 10) < 0.3).float()
    net = torch.nn.Sequential(torch.nn.Linear(55, 128), torch.nn.ReLU(), torch.nn.Linear(128, 128), torch.nn.ReLU(),
                              torch.nn.Linear(128, 10))
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3, weight_decay=1e-5)
    loss_fn = torch.nn.BCEWithLogitsLoss()
    rates = []
    for _ in range(a.repeats):
        perm = torch.randperm(a.samples)
        t0 = time.perf_counter()
        for s in range(0, a.samples, a.batch):
            idx = perm[s:s + a.batch]
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(net(x[idx]), y[idx])
            loss.backward()
            opt.step()
        rates.append(a.samples / (time.perf_counter() - t0))
    rates.sort()
    print(f"torch {torch.__version__} threads {a.threads} batch {a.batch}: median {rates[len(rates) // 2]:.0f} samples/s")


if __name__ == "__main__":
    main()
