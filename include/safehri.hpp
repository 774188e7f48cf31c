/*
 * safehri.hpp: a header-only C++17 RAII wrapper over the safehri C ABI (safehri.h).
 * Handles are move-only and released in their destructors; every failed call throws
 * safehri::Error carrying the status and the library's message.
 *
 * SPDX-License-Identifier: MIT OR Apache-2.0
 */
#ifndef SAFEHRI_HPP
#define SAFEHRI_HPP

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "safehri.h"

namespace safehri {

/** A failed safehri call: the status and the library's message. */
class Error : public std::runtime_error {
public:
    /** An error for `status` with the message `what`. */
    Error(SafeHriStatus status, const std::string &what) : std::runtime_error(what), status_(status) {}
    /** The status the call returned. */
    SafeHriStatus status() const noexcept { return status_; }

private:
    SafeHriStatus status_;
};

/** Throws safehri::Error unless `status` is SAFEHRI_STATUS_OK. */
inline void check(SafeHriStatus status) {
    if (status != SAFEHRI_STATUS_OK) {
        throw Error(status, std::string(safehri_status_name(status)) + ": " + safehri_last_error());
    }
}

namespace detail {
struct ConfigDeleter {
    void operator()(SafeHriConfig *c) const noexcept { safehri_config_free(c); }
};
struct AgentDeleter {
    void operator()(SafeHriAgent *a) const noexcept { safehri_agent_free(a); }
};
} // namespace detail

/** An owned configuration. */
class Config {
public:
    /** The default configuration. */
    static Config defaults() {
        SafeHriConfig *c = nullptr;
        check(safehri_config_new_default(&c));
        return Config(c);
    }
    /** A configuration from TOML text (missing fields take their defaults). */
    static Config from_toml(const std::string &text) {
        SafeHriConfig *c = nullptr;
        check(safehri_config_from_toml(text.c_str(), &c));
        return Config(c);
    }
    /** A configuration from JSON text (missing fields take their defaults). */
    static Config from_json(const std::string &text) {
        SafeHriConfig *c = nullptr;
        check(safehri_config_from_json(text.c_str(), &c));
        return Config(c);
    }
    /** Takes ownership of a handle from the C ABI. */
    explicit Config(SafeHriConfig *raw) : handle_(raw) {}

    /** The numeric field at a dotted path, e.g. "human.k1_p". */
    double number(const std::string &path) const {
        double v = 0.0;
        check(safehri_config_get_number(handle_.get(), path.c_str(), &v));
        return v;
    }
    /** Sets the numeric field at a dotted path (validated). */
    Config &set(const std::string &path, double value) {
        check(safehri_config_set_number(handle_.get(), path.c_str(), value));
        return *this;
    }
    /** The configuration as TOML text. */
    std::string to_toml() const {
        std::size_t len = 0;
        SafeHriStatus s = safehri_config_to_toml(handle_.get(), nullptr, 0, &len);
        if (s != SAFEHRI_STATUS_BUFFER_TOO_SMALL) {
            check(s);
        }
        std::string text(len, '\0');
        check(safehri_config_to_toml(handle_.get(), &text[0], text.size(), &len));
        text.resize(len - 1);
        return text;
    }
    /** The C handle (still owned by this object). */
    const SafeHriConfig *get() const noexcept { return handle_.get(); }

private:
    std::unique_ptr<SafeHriConfig, detail::ConfigDeleter> handle_;
};

/** An owned agent. */
class Agent {
public:
    /** An agent with a copy of `config`. */
    explicit Agent(const Config &config) {
        SafeHriAgent *a = nullptr;
        check(safehri_agent_new(config.get(), &a));
        handle_.reset(a);
        check(safehri_agent_dims(a, &dims_));
    }
    /** An agent from saved state bytes. */
    static Agent from_state(const std::vector<std::uint8_t> &bytes) {
        SafeHriAgent *a = nullptr;
        check(safehri_agent_new_from_state(bytes.data(), bytes.size(), &a));
        return Agent(a);
    }

    /** Sizes of the agent's arrays. */
    const SafeHriDims &dims() const noexcept { return dims_; }

    /** One step; `humans` holds per human its state then its goal. `reference` (dim values)
     *  is needed by the external strategy only. Does not allocate. */
    SafeHriOutput step(const double *robot, const double *robot_goal, const double *humans,
                       std::size_t humans_len, const double *reference = nullptr) {
        SafeHriObservation obs;
        obs.robot = robot;
        obs.robot_len = dims_.state_len;
        obs.robot_goal = robot_goal;
        obs.robot_goal_len = dims_.dim;
        obs.humans = humans;
        obs.humans_len = humans_len;
        obs.external_reference = reference;
        obs.external_reference_len = reference ? dims_.dim : 0;
        SafeHriOutput out;
        check(safehri_agent_step(handle_.get(), &obs, &out));
        return out;
    }
    /** Back to the state right after creation (every slot present and every goal known again). */
    void reset() { check(safehri_agent_reset(handle_.get())); }
    /** Marks slot `index` as holding a person or empty from the next step on (see
     *  safehri_agent_set_present: an absent slot's values in `humans` are not read). */
    void set_present(std::uint32_t index, bool present) {
        check(safehri_agent_set_present(handle_.get(), index, present));
    }
    /** Whether slot `index` holds a person. */
    bool present(std::uint32_t index) const {
        bool p = true;
        check(safehri_agent_get_present(handle_.get(), index, &p));
        return p;
    }
    /** Marks the goal of the person in slot `index` as known or unknown from the next step on
     *  (see safehri_agent_set_goal_known: an unknown goal's values in `humans` are not read,
     *  and the person is predicted as if their goal were where they stand). */
    void set_goal_known(std::uint32_t index, bool known) {
        check(safehri_agent_set_goal_known(handle_.get(), index, known));
    }
    /** Whether the goal of the person in slot `index` is known. */
    bool goal_known(std::uint32_t index) const {
        bool k = true;
        check(safehri_agent_get_goal_known(handle_.get(), index, &k));
        return k;
    }
    /** Chooses the reference strategy. */
    void set_strategy(SafeHriStrategy s) {
        check(safehri_agent_set_strategy(handle_.get(), static_cast<std::int32_t>(s)));
    }
    /** Turns the safety monitor on or off. */
    void set_safety_enabled(bool on) { check(safehri_agent_set_safety_enabled(handle_.get(), on)); }
    /** The whole state as bytes. */
    std::vector<std::uint8_t> save() const {
        std::size_t len = 0;
        check(safehri_agent_state_size(handle_.get(), &len));
        std::vector<std::uint8_t> bytes(len);
        check(safehri_agent_save(handle_.get(), bytes.data(), bytes.size(), &len));
        bytes.resize(len);
        return bytes;
    }
    /** Replaces the whole state with saved bytes. */
    void restore(const std::vector<std::uint8_t> &bytes) {
        check(safehri_agent_restore(handle_.get(), bytes.data(), bytes.size()));
        check(safehri_agent_dims(handle_.get(), &dims_));
    }
    /** theta of a human, row-major theta_rows x theta_cols. */
    std::vector<double> theta(std::size_t human = 0) const {
        std::vector<double> v(dims_.theta_rows * dims_.theta_cols);
        check(safehri_agent_get_theta(handle_.get(), human, v.data(), v.size()));
        return v;
    }
    /** The C handle (still owned by this object). */
    SafeHriAgent *get() const noexcept { return handle_.get(); }

private:
    explicit Agent(SafeHriAgent *raw) : handle_(raw) { check(safehri_agent_dims(raw, &dims_)); }
    std::unique_ptr<SafeHriAgent, detail::AgentDeleter> handle_;
    SafeHriDims dims_{};
};

} // namespace safehri

#endif
