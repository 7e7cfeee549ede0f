"""An example user controller: a PI yaw-rate law with anti-windup.

    acm-sim simulate lane_change --mu 0.07 --controller examples.pi_yaw:PiYawRate
    acm-sim run lane_change --mu 0.07 --controller p --swap-at 4:examples.pi_yaw:PiYawRate

δr = Kp·ΔΨ̇ + Ki·∫ΔΨ̇ dt, ΔΨ̇ = Ψ̇ − Ψ̇des (the signs of the built-in P law, δr = P·ΔΨ̇; our
δr > 0 points the rear wheels left). Kp is the built-in P gain of the run's design (1.3 s);
the integral removes the steady-state yaw-rate error P leaves (|S(0)| ≈ 0.09 with P alone,
docs/control.md). The integral stops growing while the command is beyond the rear
actuator's limit (conditional integration), so a long saturation does not wind it up.

The host (yaw_controller/user.py) computes Ψ̇des and ΔΨ̇, saturates at the actuator's limit,
makes swaps to and from this controller bumpless and holds the last command should a step
raise, return NaN or overrun its 1 ms budget. This class only holds its own state.
"""

from __future__ import annotations

from yaw_controller.user import UserContext, UserInput

KI = 2.0  # integral gain [1]: the PI zero at Ki/Kp ≈ 1.5 rad/s, well below the loop's crossover


class PiYawRate:
    def __init__(self, context: UserContext) -> None:
        self.kp = context.design.p_gain
        self.ki = KI
        self.dt = context.dt
        self.limit = context.max_angle
        self.integral = 0.0  # ∫ΔΨ̇ dt [rad]

    def step(self, inp: UserInput) -> float:
        error = inp.yaw_rate_error
        command = self.kp * error + self.ki * self.integral
        if abs(command) < self.limit or command * error < 0.0:  # no wind-up at the limit
            self.integral += error * self.dt
        return command
