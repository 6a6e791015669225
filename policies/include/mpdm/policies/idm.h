#pragma once
// Intelligent Driver Model (Treiber, Hennecke, Helbing 2000): longitudinal control of every
// simulated vehicle, ego included.

namespace mpdm {

struct IdmParams {
  double v0 = 30.0;    // desired speed, m/s
  double T = 1.5;      // desired time gap, s
  double s0 = 2.0;     // jam distance, m
  double a = 1.0;      // maximum acceleration, m/s^2
  double b = 1.5;      // comfortable deceleration, m/s^2 (positive)
  double delta = 4.0;  // acceleration exponent
};

// Throws std::invalid_argument naming the first bad field (all must be finite and positive).
void Validate(const IdmParams& p);

// dv/dt = a [1 - (v/v0)^delta - (s*(v, dv)/gap)^2], s* = s0 + max(0, vT + v dv / (2 sqrt(ab))),
// dv = v - v_lead. gap = +infinity (no leader: a virtual leader infinitely far) gives the free-road
// term alone. A gap <= 0 (overlap) returns the strongest braking the model can express, -b
// scaled by (s*/0.1 m)^2 and bounded to -9 b, so callers need no special case.
double IdmAcceleration(const IdmParams& p, double v, double gap, double v_lead);

// The ACC model of Kesting, Treiber and Helbing (2010): IDM blended with the constant-acceleration
// heuristic (CAH), which assumes the leader keeps its acceleration a_lead (capped at a) and asks
// only the deceleration that situation needs. Plain IDM brakes far harder than drivers do for a
// cut-in that is kinematically harmless (a slightly slower vehicle appearing 15 m ahead asks for
// about -8 m/s^2); the blend caps that near a_CAH - b. Where IDM asks no more than the CAH, and
// with coolness 0, it is IDM exactly; 0.99 is the paper's value. Overlaps (gap <= 0) and the free
// road keep IDM's answer.
double AccAcceleration(const IdmParams& p, double v, double gap, double v_lead, double a_lead,
                       double coolness = 0.99);

// The stationary gap at speed v in a platoon of identical drivers (dv = 0, acceleration 0):
// s_e(v) = (s0 + v T) / sqrt(1 - (v/v0)^delta), for 0 <= v < v0.
double IdmEquilibriumGap(const IdmParams& p, double v);

}  // namespace mpdm
