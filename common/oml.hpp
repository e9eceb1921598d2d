// Truth-plant effect 5: the tether current limited by the ionosphere. The tether is a bare wire
// anode: where it is biased positive against the plasma it collects electrons at the
// orbital-motion-limited (OML) rate of a thin cylinder, so the current grows along the anodic
// segment from 0, has a ceiling emf / (Res_u + Res_i) (the ohmic current of Eq. 2, reached only
// in a dense plasma), and its torque arm is no longer L/2.
//
// Model (Sanmartin, Martinez-Sanchez & Ahedo, "Bare wire anodes for electrodynamic tethers",
// J. Propulsion Power 9(3), 1993, 353-360). xi = distance from the anodic end, I(xi) the current
// in the wire, Delta(xi) = tether potential - plasma potential (the bias), E = |emf| / L the
// motional field along the tether (taken uniform: the velocity varies by L/(2r) = 3e-4 of
// itself along the tether), sigma A = L / Res_i the wire's conductance per length:
//     dI/dxi     = k_oml sqrt(Delta)     (Delta > 0; ion collection where Delta < 0 neglected)
//     dDelta/dxi = I / (sigma A) - E
//     k_oml      = (e n_e p / pi) sqrt(2 e / m_e),  p = 2 sqrt(pi A) the perimeter of a round wire
//     I(0) = 0,   Delta(L) = -I(L) Res_u   (the load Res_u and an ideal contactor at the cathodic
//                                          end close the circuit through the plasma)
// The unknown anodic bias Delta(0) in (0, E L] is found by bracketing (Boost.Math TOMS 748).
// The current through the load is I_L = I(L)
// (the paper's I); the generalized force uses the integral of the profile:
//     F_theta2 = -B int_0^L s I(s) ds      (s from the pin; = -B I L^2/2 for a uniform I)
// Sign and ends: for emf > 0 the conventional current flows in the wire from the pin to the tip,
// so electrons enter near the tip: the anode is the tip, the current is largest at the pin and
// the torque arm (the force's centroid int s I ds / int I ds, L/2 for a uniform current) is
// below L/2. For emf < 0 everything mirrors (anode at the pin, arm
// above L/2). Idealization: a contactor and the load at whichever end is cathodic (a real
// system has them at the satellite; with emf < 0 it would collect ions, a much smaller current).
//
// Limits (tested): n_e -> infinity: I_L -> emf / (Res_u + Res_i), I uniform, arm L/2 (Eq. 2).
// Short tether / thin plasma, Res_i -> 0 and Res_u = 0: Delta = E (L - xi), the closed form
//     I(xi) = (2/3) k_oml sqrt(E) [L^(3/2) - (L - xi)^(3/2)],   I_L = (2/3) k_oml sqrt(E) L^(3/2),
// int I ds = (3/5) I_L L, and with the anode at the tip (s = L - xi) the torque arm 5 L / 14.
// Solution: along the anodic segment the first integral g I^2/2 - E I = (2/3) k (Delta^1.5 -
// Delta0^1.5) (g = Res_i / L) gives I(Delta) explicitly; in u = sqrt(Delta / Delta0) the
// segment's length (10-point Gauss-Legendre, Boost.Math) and the profile's integrals (RK4 in u,
// n_steps cells) are integrals of smooth functions, without the stiffness of the xi-ODE in a
// dense plasma. Beyond the segment I is constant and the bias falls linearly.
//
// Electron density with a day/night variation (a documented stand-in, not a model of the
// ionosphere): two levels joined by a smooth terminator in the solar zenith angle chi of the
// satellite (the orbit is equatorial, the Sun in the orbit plane at the fixed inertial longitude
// lambda_S, the year's motion neglected):
//     n_e = n_night + (n_day - n_night) (1 + tanh(cos chi / w)) / 2,  cos chi = cos(theta1 - lambda_S)
// Defaults n_day = 1e11 m^-3, n_night = 1e10 m^-3 at the paper's 1300 km altitude: the order of
// magnitude of the topside ionosphere there in the International Reference Ionosphere (Bilitza
// et al., "International Reference Ionosphere 2016", Space Weather 15, 2017; solar-minimum to
// moderate activity), not an IRI evaluation; w = 0.1 (terminator about 11 deg wide).
//
// Contracts: pure functions; no allocation. Delta, I in volts and amperes; k_oml in A/(m V^1/2).
#pragma once

namespace tether {

constexpr double kElementaryCharge_C = 1.602176634e-19;  // CODATA 2018 (exact)
constexpr double kElectronMass_kg = 9.1093837015e-31;    // CODATA 2018

// (e n_e p / pi) sqrt(2 e / m_e).
double oml_k_A_per_m_sqrtV(double n_e_m3, double perimeter_m);

struct OmlProfile {
  double load_current_A = 0;   // I_L, signed like the emf (the paper's I)
  double integral_A_m = 0;     // int_0^L I ds (the force is B times it), signed like the emf
  double moment_A_m2 = 0;      // int_0^L s I(s) ds, s from the pin, signed like the emf
  double power_W = 0;          // I_L^2 Res_u + int I^2 Res_i / L ds (load and wire)
  double anodic_length_m = 0;  // length of the segment with Delta > 0
  double anode_bias_V = 0;     // Delta(0) > 0 (0 when emf = 0)
};

// The profile for the emf, the wire's resistance Res_i, the load Res_u >= 0 (finite) and k_oml.
OmlProfile oml_profile(double emf_V, double length_m, double res_i_ohm, double res_u_ohm,
                       double k_oml, int n_steps = 32);

// The day/night electron density above.
double electron_density_m3(double theta1_rad, double sun_longitude_rad, double n_day_m3,
                           double n_night_m3, double terminator_width);

}  // namespace tether
