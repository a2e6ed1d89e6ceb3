"""The baseline the trainer's update speed is judged against: one DDPG update
as a plain PyTorch user writes it (after CleanRL's ddpg_continuous_action.py):
nn.Linear networks of the trainer's shapes (actor 29-300-600-3 with tanh
steer and sigmoid pedals, critic 32-300-600-1 on [s, a]), torch.optim.Adam,
soft target updates, one thread.

Run by `cargo bench -p trainer --bench updates` with the project's .venv:
    python ddpg_reference.py BATCH UPDATES
prints one line, `updates_per_second <float>`.
"""

import sys
import time

import torch
import torch.nn as nn

OBS, ACT = 29, 3


class Actor(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OBS, 300)
        self.fc2 = nn.Linear(300, 600)
        self.fc_mu = nn.Linear(600, ACT)

    def forward(self, x):
        x = torch.relu(self.fc1(x))
        x = torch.relu(self.fc2(x))
        y = self.fc_mu(x)
        return torch.cat([torch.tanh(y[:, :1]), torch.sigmoid(y[:, 1:])], 1)


class Critic(nn.Module):
    def __init__(self):
        super().__init__()
        self.fc1 = nn.Linear(OBS + ACT, 300)
        self.fc2 = nn.Linear(300, 600)
        self.fc3 = nn.Linear(600, 1)

    def forward(self, x, a):
        x = torch.relu(self.fc1(torch.cat([x, a], 1)))
        x = torch.relu(self.fc2(x))
        return self.fc3(x)


def main():
    batch, updates = int(sys.argv[1]), int(sys.argv[2])
    torch.set_num_threads(1)
    torch.manual_seed(0)
    gamma, tau = 0.99, 0.001
    actor, qf1 = Actor(), Critic()
    target_actor, qf1_target = Actor(), Critic()
    target_actor.load_state_dict(actor.state_dict())
    qf1_target.load_state_dict(qf1.state_dict())
    q_optimizer = torch.optim.Adam(qf1.parameters(), lr=1e-3)
    actor_optimizer = torch.optim.Adam(actor.parameters(), lr=1e-4)

    # A replay buffer of random transitions, sampled like the trainer's.
    n = 20_000
    obs, next_obs = torch.rand(n, OBS), torch.rand(n, OBS)
    actions, rewards, dones = torch.rand(n, ACT), torch.rand(n, 1), torch.zeros(n, 1)

    def update():
        idx = torch.randint(0, n, (batch,))
        o, a, r, no, d = obs[idx], actions[idx], rewards[idx], next_obs[idx], dones[idx]
        with torch.no_grad():
            next_q = qf1_target(no, target_actor(no))
            target = r + (1 - d) * gamma * next_q
        qf1_loss = nn.functional.mse_loss(qf1(o, a), target)
        q_optimizer.zero_grad()
        qf1_loss.backward()
        q_optimizer.step()

        actor_loss = -qf1(o, actor(o)).mean()
        actor_optimizer.zero_grad()
        actor_loss.backward()
        actor_optimizer.step()

        for p, tp in zip(actor.parameters(), target_actor.parameters()):
            tp.data.copy_(tau * p.data + (1 - tau) * tp.data)
        for p, tp in zip(qf1.parameters(), qf1_target.parameters()):
            tp.data.copy_(tau * p.data + (1 - tau) * tp.data)
        return qf1_loss.item(), actor_loss.item()

    for _ in range(10):
        update()
    start = time.perf_counter()
    for _ in range(updates):
        update()
    print(f"updates_per_second {updates / (time.perf_counter() - start):.3f}")


if __name__ == "__main__":
    main()
