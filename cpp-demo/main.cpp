// safehri C++ demo: the paper's scene simulated in C++ (a double-integrator robot and a
// potential-field person, u_H = -K1 (x_H - x_G) + gamma / d^2 K2 (x_H - x_R), with the gains
// of the library's default configuration), calling safehri every step, for every strategy with
// the safety monitor on and off. Prints a table and writes a per-step CSV.
//
// usage: safehri_demo [--episodes N] [--steps N] [--csv PATH]
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "safehri.hpp"

namespace {

using Vec2 = std::array<double, 2>;

struct Body {
    Vec2 p{0.0, 0.0};
    Vec2 v{0.0, 0.0};
};

// Double integrator: p += dt v + dt^2/2 u, v += dt u.
void integrate(Body &b, const Vec2 &u, double dt) {
    for (int i = 0; i < 2; ++i) {
        b.p[i] += dt * b.v[i] + 0.5 * dt * dt * u[i];
        b.v[i] += dt * u[i];
    }
}

double distance(const Vec2 &a, const Vec2 &b) { return std::hypot(a[0] - b[0], a[1] - b[1]); }

// The simulated person's gains (read from the library's configuration).
struct HumanGains {
    double k1_p, k1_v, k2_p, k2_v, gamma;
};

// u_H = -K1 (x_H - x_G) + gamma / d^2 K2 (x_H - x_R), K1 = [k1_p I, k1_v I], K2 = [k2_p I, k2_v I].
Vec2 human_control(const HumanGains &g, const Body &h, const Body &r, const Vec2 &goal) {
    double dx = h.p[0] - r.p[0], dy = h.p[1] - r.p[1];
    double push = g.gamma / std::max(dx * dx + dy * dy, 1e-6);
    Vec2 u{};
    for (int i = 0; i < 2; ++i) {
        u[i] = -g.k1_p * (h.p[i] - goal[i]) - g.k1_v * h.v[i] +
               push * (g.k2_p * (h.p[i] - r.p[i]) + g.k2_v * (h.v[i] - r.v[i]));
    }
    return u;
}

struct Run {
    const char *name;
    SafeHriStrategy strategy;
    bool safety;
};

struct Summary {
    double interventions = 0.0;     // mean per episode
    double min_distance = 1e300;    // over every step of every episode
    double final_error = 0.0;       // mean over episodes of the mean of the last 10 steps
    long below_dmin = 0;            // steps closer than d_min
    double us_per_step = 0.0;       // mean time of one safehri step
};

struct Options {
    int episodes = 10;
    int steps = 150;
    std::string csv = "safehri_demo.csv";
};

Options parse(int argc, char **argv) {
    Options o;
    for (int i = 1; i < argc; ++i) {
        std::string a = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) {
                throw std::runtime_error(a + " needs a value");
            }
            return argv[++i];
        };
        if (a == "--episodes") {
            o.episodes = std::max(1, std::atoi(next().c_str()));
        } else if (a == "--steps") {
            o.steps = std::max(10, std::atoi(next().c_str()));
        } else if (a == "--csv") {
            o.csv = next();
        } else {
            throw std::runtime_error("unknown argument " + a +
                                     "\nusage: safehri_demo [--episodes N] [--steps N] [--csv PATH]");
        }
    }
    return o;
}

// Draws a scene: robot and person at rest, at least 5 m apart, goals in [-10, 10]^2.
void draw_scene(std::mt19937_64 &rng, Body &robot, Body &human, Vec2 &robot_goal, Vec2 &human_goal) {
    std::uniform_real_distribution<double> world(-10.0, 10.0);
    do {
        robot = Body{{world(rng), world(rng)}, {0.0, 0.0}};
        human = Body{{world(rng), world(rng)}, {0.0, 0.0}};
        robot_goal = {world(rng), world(rng)};
        human_goal = {world(rng), world(rng)};
    } while (distance(robot.p, human.p) < 5.0);
}

} // namespace

int main(int argc, char **argv) {
    try {
        const Options opt = parse(argc, argv);
        safehri::Config config = safehri::Config::defaults();
        const double dt = config.number("dt");
        const double d_min = config.number("safety.d_min");
        const double u_max = config.number("robot.u_max");
        const HumanGains gains{config.number("human.k1_p"), config.number("human.k1_v"),
                               config.number("human.k2_p"), config.number("human.k2_v"),
                               config.number("human.gamma")};
        std::printf("safehri %s (C ABI %u), dt %.2f s, d_min %.1f m, %d episodes x %d steps\n",
                    safehri_version(), safehri_abi_version(), dt, d_min, opt.episodes, opt.steps);

        const std::vector<Run> runs = {
            {"risk_neutral", SAFEHRI_STRATEGY_RISK_NEUTRAL, true},
            {"risk_neutral", SAFEHRI_STRATEGY_RISK_NEUTRAL, false},
            {"risk_seeking", SAFEHRI_STRATEGY_RISK_SEEKING, true},
            {"risk_seeking", SAFEHRI_STRATEGY_RISK_SEEKING, false},
            {"risk_averse", SAFEHRI_STRATEGY_RISK_AVERSE, true},
            {"risk_averse", SAFEHRI_STRATEGY_RISK_AVERSE, false},
            {"external", SAFEHRI_STRATEGY_EXTERNAL, true},
            {"external", SAFEHRI_STRATEGY_EXTERNAL, false},
        };

        std::ofstream csv(opt.csv);
        if (!csv) {
            throw std::runtime_error("cannot write " + opt.csv);
        }
        csv << "strategy,safety,episode,step,robot_x,robot_y,human_x,human_y,u_x,u_y,phi,distance,"
               "intervention,infeasible,prediction_error,theta_uncertainty\n";

        std::vector<Summary> summaries;
        for (const Run &run : runs) {
            Summary s;
            double total_us = 0.0;
            long timed = 0;
            for (int e = 0; e < opt.episodes; ++e) {
                // The same scenes and noise for every strategy.
                std::mt19937_64 rng(1000 + static_cast<unsigned>(e));
                std::normal_distribution<double> noise(0.0, 0.01);
                std::uniform_real_distribution<double> world(-10.0, 10.0);
                Body robot, human;
                Vec2 robot_goal, human_goal;
                draw_scene(rng, robot, human, robot_goal, human_goal);

                safehri::Agent agent(config);
                agent.set_strategy(run.strategy);
                agent.set_safety_enabled(run.safety);
                std::vector<double> errors;
                SafeHriOutput out{};
                for (int k = 0; k < opt.steps; ++k) {
                    const double x_r[4] = {robot.p[0], robot.p[1], robot.v[0], robot.v[1]};
                    const double humans[6] = {human.p[0], human.p[1], human.v[0],
                                              human.v[1], human_goal[0], human_goal[1]};
                    // The external reference: a hurried straight line to the goal.
                    double reference[2];
                    for (int i = 0; i < 2; ++i) {
                        double u = -3.0 * (robot.p[i] - robot_goal[i]) - 2.5 * robot.v[i];
                        reference[i] = std::clamp(u, -u_max, u_max);
                    }
                    auto t0 = std::chrono::steady_clock::now();
                    out = agent.step(x_r, robot_goal.data(), humans, 6,
                                     run.strategy == SAFEHRI_STRATEGY_EXTERNAL ? reference : nullptr);
                    auto t1 = std::chrono::steady_clock::now();
                    total_us += std::chrono::duration<double, std::micro>(t1 - t0).count();
                    ++timed;

                    const Vec2 u_h = human_control(gains, human, robot, human_goal);
                    integrate(robot, {out.u[0], out.u[1]}, dt);
                    integrate(human, u_h, dt);
                    for (int i = 0; i < 2; ++i) {
                        human.p[i] += noise(rng);
                        human.v[i] += noise(rng);
                    }
                    const double d = distance(robot.p, human.p);
                    s.min_distance = std::min(s.min_distance, d);
                    s.below_dmin += d < d_min ? 1 : 0;
                    errors.push_back(out.prediction_error);
                    if (distance(human.p, human_goal) < 0.5) {
                        human_goal = {world(rng), world(rng)};
                    }
                    if (distance(robot.p, robot_goal) < 0.5) {
                        robot_goal = {world(rng), world(rng)};
                    }
                    csv << run.name << ',' << (run.safety ? "on" : "off") << ',' << e << ',' << k
                        << ',' << robot.p[0] << ',' << robot.p[1] << ',' << human.p[0] << ','
                        << human.p[1] << ',' << out.u[0] << ',' << out.u[1] << ',' << out.phi << ','
                        << d << ',' << (out.intervention ? 1 : 0) << ','
                        << (out.infeasible ? 1 : 0) << ',' << out.prediction_error << ','
                        << out.theta_uncertainty << '\n';
                }
                s.interventions += static_cast<double>(out.interventions) / opt.episodes;
                const std::size_t tail = std::min<std::size_t>(10, errors.size());
                double mean = 0.0;
                for (std::size_t i = errors.size() - tail; i < errors.size(); ++i) {
                    mean += errors[i] / static_cast<double>(tail);
                }
                s.final_error += mean / opt.episodes;
            }
            s.us_per_step = total_us / static_cast<double>(timed);
            summaries.push_back(s);
        }

        std::printf("\n%-13s %-7s %14s %14s %12s %14s %10s\n", "strategy", "safety",
                    "interventions", "min dist (m)", "steps<d_min", "final err (m)", "us/step");
        for (std::size_t i = 0; i < runs.size(); ++i) {
            const Summary &s = summaries[i];
            std::printf("%-13s %-7s %14.1f %14.2f %12ld %14.4f %10.1f\n", runs[i].name,
                        runs[i].safety ? "on" : "off", s.interventions, s.min_distance,
                        s.below_dmin, s.final_error, s.us_per_step);
        }
        std::printf("\ninterventions: mean per episode; min dist: over all episodes; final err: "
                    "mean |x_H(k) - x_H(k|k-1)| over the last 10 steps\n");

        // Save and restore: a restored agent continues bit-identically.
        safehri::Agent a(config);
        a.set_strategy(SAFEHRI_STRATEGY_RISK_SEEKING);
        const double x_r[4] = {-4.0, 0.0, 0.0, 0.0}, goal[2] = {5.0, 0.0};
        double humans[6] = {2.0, -3.0, 0.0, 0.8, 2.0, 6.0};
        for (int k = 0; k < 20; ++k) {
            a.step(x_r, goal, humans, 6);
            humans[1] += 0.08;
        }
        const std::vector<std::uint8_t> state = a.save();
        safehri::Agent b = safehri::Agent::from_state(state);
        bool same = true;
        for (int k = 0; k < 20; ++k) {
            SafeHriOutput oa = a.step(x_r, goal, humans, 6);
            SafeHriOutput ob = b.step(x_r, goal, humans, 6);
            same = same && std::memcmp(&oa, &ob, sizeof oa) == 0;
            humans[1] += 0.08;
        }
        std::printf("save/restore: %zu bytes, continuation %s\n", state.size(),
                    same ? "bit-identical" : "DIFFERENT");

        // An empty slot (C ABI 4): a two-slot agent whose slot 1 is marked absent does not
        // read that row (NaN here) and steps as the one-person agent.
        safehri::Agent pair(safehri::Config::from_toml("humans = 2\n"));
        safehri::Agent single(safehri::Config::defaults());
        pair.set_present(1, false);
        double rows[12] = {2.0, -3.0, 0.0, 0.8, 2.0, 6.0, NAN, NAN, NAN, NAN, NAN, NAN};
        bool empty_ok = !pair.present(1);
        for (int k = 0; k < 20; ++k) {
            SafeHriOutput op = pair.step(x_r, goal, rows, 12);
            SafeHriOutput os = single.step(x_r, goal, rows, 6);
            empty_ok = empty_ok && std::memcmp(&op, &os, sizeof op) == 0;
            rows[1] += 0.08;
        }
        std::printf("empty slot: %s\n", empty_ok ? "skipped, as one person" : "DIFFERENT");
        same = same && empty_ok;

        // Errors come back as exceptions carrying the status, and the agent stays usable.
        try {
            const double bad[4] = {NAN, 0.0, 0.0, 0.0};
            b.step(bad, goal, humans, 6);
            std::printf("error path: no error raised\n");
            same = false;
        } catch (const safehri::Error &err) {
            std::printf("error path: %s\n", err.what());
            same = same && err.status() == SAFEHRI_STATUS_INVALID_INPUT;
        }
        b.step(x_r, goal, humans, 6);
        std::printf("wrote %s\n", opt.csv.c_str());
        return same ? 0 : 1;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "safehri_demo: %s\n", e.what());
        return 2;
    }
}
