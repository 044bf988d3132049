#pragma once
/// \file contract.hpp
/// The LCM contract's names in C++: default channels and URL.  The Python
/// tools hold the same in tools/contact_tools/contract.py (a test checks
/// that the two agree).  The message types are lcm_types/*.lcm.

namespace contactd::contract {

inline constexpr const char* kJointStateChannel = "JOINT_STATE";  ///< joint_state_v2_t or joint_state_t
inline constexpr const char* kTruthChannel = "CONTACT_TRUTH";  ///< contact_estimate_t, METHOD_GROUND_TRUTH (simulator)
inline constexpr const char* kResidualChannel = "CONTACT_RESIDUAL";    ///< residual_t
inline constexpr const char* kPinvChannel = "CONTACT_PINV";            ///< contact_estimate_t, METHOD_PSEUDOINVERSE
inline constexpr const char* kCpfChannel = "CONTACT_CPF";              ///< contact_estimate_t, METHOD_PARTICLE_FILTER
inline constexpr const char* kParticlesChannel = "CONTACT_PARTICLES";  ///< contact_particles_t
inline constexpr const char* kStatusChannel = "CONTACT_STATUS";        ///< contactd_status_v2_t

/// Multicast that stays on this host for what is sent (ttl=0); what is
/// received is restricted by scripts/firewall.sh and authentication.
inline constexpr const char* kDefaultLcmUrl = "udpm://239.255.76.67:7667?ttl=0";

/// Length of the HMAC-SHA256 tag in joint_state_v2_t.mac, bytes.
inline constexpr int kMacLength = 32;

}  // namespace contactd::contract
