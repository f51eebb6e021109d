// krc4-sim: a KUKA KRC4 + RSI emulator for the sensor side (lib/rsi/krc4_sim.h does the work).
#include <getopt.h>
#include <signal.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "rsi/krc4_sim.h"

namespace {

const char kUsage[] = R"(Usage: krc4-sim [OPTION]...
Emulates a KUKA KRC4 running RSI: every cycle it sends <Rob Type="KUKA"> (built from the SEND
section of the RSI configuration) to the sensor, checks the <Sen> answer as RSI does (Type, IPOC,
structure per RECEIVE), applies RKorr to a simulated robot and stops with RSITimeout after
Timeout late cycles. Datagrams go only to the --sensor address.

Configuration and connection
  --config FILE          RSI Ethernet configuration XML (default rsi/sensorguide.xml)
  --sensor HOST:PORT     sensor to send to, IPv4 (default: IP_NUMBER:PORT of the config)
  --bind HOST:PORT       local address of the controller socket (default 0.0.0.0:0)
  --notation attributes|elements
                         how values are written in <Rob> (default attributes)

Run
  --cycle-ms 4|12        RSI cycle: 4 (#IPO_FAST, default) or 12 (#IPO)
  --cycles N             stop after N cycles
  --seconds S            stop after S seconds (default: run until Ctrl-C)
  --mode absolute|relative
                         RSI_ON(#ABSOLUTE) (default) or RSI_ON(#RELATIVE)
  --start-pose X,Y,Z,A,B,C
                         pose at RSI_ON, base frame, mm and deg (default 500,0,800,180,0,180)
  --ipoc-start N         first IPOC (default: the monotonic clock in ms)
  --no-realtime          do not try SCHED_FIFO and memory locking
  --rt-priority N        SCHED_FIFO priority (default 50); without permission the run continues
                         with normal scheduling and the summary says so
  --cpu N                run the exchange on CPU N only (with real time), away from the
                         cameras' network traffic (fake-rig --cpu) on a small host

Robot (how the actual pose RIst follows the commanded RSol; on by default)
  --dead-time-cycles N   whole cycles before RSol shows in RIst (default 3)
  --drive-bandwidth-hz F natural frequency of the drives' second-order response per Cartesian
                         component, Hz (default 10; 0 = no lag beyond the dead time)
  --drive-damping Z      damping ratio of that response (default 1.0: no overshoot)
  --ideal-robot          dead time 0 and no drive lag: RIst = RSol of the same telegram
                         (a ramp is followed --dead-time-cycles x cycle + 2 Z / (2 pi F) behind)

RSI objects
  --context FILE         read the ETHERNET object's Precision and Timeout from an RSI context
                         written by RSIVisual (RSI 4.x .rsix or RSI 3.x .rsi.xml); --precision and
                         --timeout override it
  --precision N          ETHERNET Precision: decimals of RIst and RSol in <Rob> (default 1, RSI's
                         default; the shipped context sets 4)
  --timeout N            ETHERNET Timeout: late cycles before RSITimeout (default 100)
  --timeout-mode cumulative|consecutive
                         count all late cycles (default) or only consecutive ones
  --protocol-errors stop|late
                         a malformed answer stops the run (default) or counts as late
  --poscorr-lower X,Y,Z  POSCORR lower limits, mm (default -150,-250,-200)
  --poscorr-upper X,Y,Z  POSCORR upper limits, mm (default 150,250,200)
  --poscorr-rot DEG      POSCORR MaxRotAngle for each of A, B, C, deg (default 35)
                         (POSCORR clamps the total correction silently, like RSI)
  --poscorrmon-trans MM  POSCORRMON: stop when the overall correction POSCORR lets through
                         exceeds MM (default 340, 0 = off)
  --poscorrmon-rot DEG   POSCORRMON: stop when its A, B or C exceeds DEG (default 32, 0 = off)
  --stop-input VALUE@N   the STOP object's input (mode ExitMoveCorr) is VALUE from cycle N on
                         (repeatable); its rising edge ends RSI_MOVECORR and the run (exit 0,
                         result STOP). Already non-zero at cycle 0 is no edge.

Inputs (SEND elements that are not DEF_ built-ins; they start at 0)
  --engage-input TAG     the engage switch (default: Engage if configured, else the first BOOL)
  --engage-at-cycle N    set the engage input to 1 from cycle N on (repeatable)
  --disengage-at-cycle N set it to 0 from cycle N on (repeatable)
  --input TAG=VALUE@N    set any numeric SEND input to VALUE from cycle N on (repeatable)

Fault injection (SET: "10,20-25" cycles and ranges, "%50" every 50th cycle, "p0.01" random)
  --drop SET             do not send these cycles' telegrams
  --duplicate SET        send these telegrams twice
  --reorder SET          hold these telegrams and send them after the next cycle's one
  --corrupt SET          send damaged telegrams (truncated, wrong Type, non-numeric value,
                         no IPOC, random bytes, in turn)
  --burst SET            first re-send the previous telegrams, then the current one
  --lose-answer SET      lose the sensor's answers of these cycles on the way back (RSI
                         counts them late and holds)
  --burst-size N         telegrams in a burst including the current one (default 4)
  --ipoc-jump SET        advance IPOC by an extra --ipoc-jump-ms at these cycles
  --ipoc-jump-ms MS      size of an IPOC jump (default 1000)
  --random-seed N        seed for "p" sets and random corruption (default 1; --seed is its
                         old name)
  --stall SET            stall this emulator itself for --stall-ms before these cycles, as a
                         loaded host does; cycles it sends half a cycle or more behind time are
                         counted late_host, not towards RSITimeout (a real KRC4 never slips)
  --stall-ms MS          length of a stall (default 100)

Output
  --csv FILE             per cycle: the ACTUAL robot pose (RIst of this cycle's telegram, at its
                         IPOC; pose CSV: t_ns,valid,x,y,z,a,b,c,qw,qx,qy,qz; t_ns = cycle x cycle
                         time), then cycle, ipoc, answer (ok/late), answer_us (send -> kernel
                         receive time stamp), delay, corr_x..corr_c (total correction after this
                         cycle's answer), cmd_x..cmd_c (the COMMANDED pose RSol it sets: start +
                         correction, sent in the next telegram), clamped, fault, send.<input>...,
                         recv.<RECEIVE element>... (values RSI used: HOLDON)
  --summary FILE         also write the summary as key=value lines
  --quiet                no summary on stdout
  --help                 this text

Exit status: 0 run completed, interrupted or ended by the STOP object, 1 bad usage,
configuration, socket or file error, 2 RSITimeout (the smartPAD's "Object ETHERNET1 returns error
RSIBad"), 3 protocol error in an answer, 4 POSCORRMON stop.
)";

sg::Krc4Sim* g_sim = nullptr;
void OnSignal(int) {
  if (g_sim) g_sim->Stop();
}

[[noreturn]] void Usage(const std::string& msg) {
  std::fprintf(stderr, "krc4-sim: %s\nTry 'krc4-sim --help'.\n", msg.c_str());
  std::exit(1);
}

double Num(const std::string& s, const char* opt) {
  size_t pos = 0;
  double v = 0;
  try {
    v = std::stod(s, &pos);
  } catch (const std::exception&) {
    pos = 0;
  }
  if (s.empty() || pos != s.size() || !std::isfinite(v))
    Usage(std::string(opt) + ": '" + s + "' is not a number");
  return v;
}

uint64_t Count(const std::string& s, const char* opt) {
  double v = Num(s, opt);
  if (v < 0 || v != std::floor(v)) Usage(std::string(opt) + ": '" + s + "' is not a count");
  return static_cast<uint64_t>(v);
}

std::vector<double> List(const std::string& s, size_t n, const char* opt) {
  std::vector<double> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(Num(item, opt));
  if (out.size() != n) Usage(std::string(opt) + ": expected " + std::to_string(n) + " values");
  return out;
}

void HostPort(const std::string& s, const char* opt, std::string* host, uint16_t* port) {
  size_t colon = s.rfind(':');
  if (colon == std::string::npos) Usage(std::string(opt) + ": expected HOST:PORT");
  *host = s.substr(0, colon);
  if (*host == "localhost") *host = "127.0.0.1";
  uint64_t p = Count(s.substr(colon + 1), opt);
  if (p > 65535) Usage(std::string(opt) + ": port out of range");
  *port = static_cast<uint16_t>(p);
}

sg::CycleSet Set(const std::string& s, const char* opt) {
  try {
    return sg::CycleSet::Parse(s);
  } catch (const std::invalid_argument& e) {
    Usage(std::string(opt) + ": " + e.what());
  }
}

}  // namespace

int main(int argc, char** argv) {
  enum {
    kConfig = 256,
    kSensor,
    kBind,
    kNotation,
    kCycleMs,
    kCycles,
    kSeconds,
    kMode,
    kStartPose,
    kDeadTime,
    kBandwidth,
    kDamping,
    kIdealRobot,
    kIpocStart,
    kNoRt,
    kRtPrio,
    kCpu,
    kTimeout,
    kContext,
    kPrecision,
    kStopInput,
    kTimeoutMode,
    kProtoErr,
    kPcLower,
    kPcUpper,
    kPcRot,
    kPcmTrans,
    kPcmRot,
    kEngageInput,
    kEngageAt,
    kDisengageAt,
    kInput,
    kDrop,
    kDup,
    kReorder,
    kCorrupt,
    kBurst,
    kLoseAnswer,
    kBurstSize,
    kJump,
    kJumpMs,
    kSeed,
    kStall,
    kStallMs,
    kCsv,
    kSummary,
    kQuiet,
    kHelp
  };
  static const option opts[] = {{"config", 1, nullptr, kConfig},
                                {"sensor", 1, nullptr, kSensor},
                                {"bind", 1, nullptr, kBind},
                                {"notation", 1, nullptr, kNotation},
                                {"cycle-ms", 1, nullptr, kCycleMs},
                                {"cycles", 1, nullptr, kCycles},
                                {"seconds", 1, nullptr, kSeconds},
                                {"mode", 1, nullptr, kMode},
                                {"start-pose", 1, nullptr, kStartPose},
                                {"dead-time-cycles", 1, nullptr, kDeadTime},
                                {"drive-bandwidth-hz", 1, nullptr, kBandwidth},
                                {"drive-damping", 1, nullptr, kDamping},
                                {"ideal-robot", 0, nullptr, kIdealRobot},
                                {"ipoc-start", 1, nullptr, kIpocStart},
                                {"no-realtime", 0, nullptr, kNoRt},
                                {"rt-priority", 1, nullptr, kRtPrio},
                                {"cpu", 1, nullptr, kCpu},
                                {"timeout", 1, nullptr, kTimeout},
                                {"context", 1, nullptr, kContext},
                                {"precision", 1, nullptr, kPrecision},
                                {"stop-input", 1, nullptr, kStopInput},
                                {"timeout-mode", 1, nullptr, kTimeoutMode},
                                {"protocol-errors", 1, nullptr, kProtoErr},
                                {"poscorr-lower", 1, nullptr, kPcLower},
                                {"poscorr-upper", 1, nullptr, kPcUpper},
                                {"poscorr-rot", 1, nullptr, kPcRot},
                                {"poscorrmon-trans", 1, nullptr, kPcmTrans},
                                {"poscorrmon-rot", 1, nullptr, kPcmRot},
                                {"engage-input", 1, nullptr, kEngageInput},
                                {"engage-at-cycle", 1, nullptr, kEngageAt},
                                {"disengage-at-cycle", 1, nullptr, kDisengageAt},
                                {"input", 1, nullptr, kInput},
                                {"drop", 1, nullptr, kDrop},
                                {"duplicate", 1, nullptr, kDup},
                                {"reorder", 1, nullptr, kReorder},
                                {"corrupt", 1, nullptr, kCorrupt},
                                {"burst", 1, nullptr, kBurst},
                                {"lose-answer", 1, nullptr, kLoseAnswer},
                                {"burst-size", 1, nullptr, kBurstSize},
                                {"ipoc-jump", 1, nullptr, kJump},
                                {"ipoc-jump-ms", 1, nullptr, kJumpMs},
                                {"random-seed", 1, nullptr, kSeed},
                                {"seed", 1, nullptr, kSeed},  // the old name
                                {"stall", 1, nullptr, kStall},
                                {"stall-ms", 1, nullptr, kStallMs},
                                {"csv", 1, nullptr, kCsv},
                                {"summary", 1, nullptr, kSummary},
                                {"quiet", 0, nullptr, kQuiet},
                                {"help", 0, nullptr, kHelp},
                                {nullptr, 0, nullptr, 0}};

  sg::Krc4SimOptions o;
  std::string config_path = "rsi/sensorguide.xml", sensor, bind, engage_input, summary_path;
  double seconds = -1;
  bool quiet = false, cycles_given = false, ideal_robot = false, model_given = false;
  bool precision_given = false, timeout_given = false;
  std::string context_path;
  std::vector<std::pair<uint64_t, double>> engage_script;
  std::vector<std::string> input_specs;
  int c;
  while ((c = getopt_long(argc, argv, "", opts, nullptr)) != -1) {
    const std::string a = optarg ? optarg : "";
    const char* name = nullptr;
    for (const option* p = opts; p->name; ++p)
      if (p->val == c) name = p->name;
    switch (c) {
      case kConfig:
        config_path = a;
        break;
      case kSensor:
        sensor = a;
        break;
      case kBind:
        bind = a;
        break;
      case kNotation:
        if (a == "attributes")
          o.notation = sg::RsiNotation::kAttributes;
        else if (a == "elements")
          o.notation = sg::RsiNotation::kElements;
        else
          Usage("--notation: attributes or elements");
        break;
      case kCycleMs:
        o.cycle_ms = static_cast<int>(Count(a, name));
        if (o.cycle_ms != 4 && o.cycle_ms != 12) Usage("--cycle-ms: 4 or 12");
        break;
      case kCycles:
        o.cycles = Count(a, name);
        cycles_given = true;
        break;
      case kSeconds:
        seconds = Num(a, name);
        if (seconds <= 0) Usage("--seconds: must be positive");
        break;
      case kMode:
        if (a == "absolute")
          o.relative = false;
        else if (a == "relative")
          o.relative = true;
        else
          Usage("--mode: absolute or relative");
        break;
      case kStartPose: {
        auto v = List(a, 6, name);
        std::copy(v.begin(), v.end(), o.start_pose.begin());
        break;
      }
      case kDeadTime:
        o.robot.dead_time_cycles = static_cast<int>(Count(a, name));
        if (o.robot.dead_time_cycles > 1000) Usage("--dead-time-cycles: at most 1000");
        model_given = true;
        break;
      case kBandwidth:
        o.robot.bandwidth_hz = Num(a, name);
        if (o.robot.bandwidth_hz < 0) Usage("--drive-bandwidth-hz: 0 or more");
        model_given = true;
        break;
      case kDamping:
        o.robot.damping = Num(a, name);
        if (o.robot.damping <= 0) Usage("--drive-damping: must be positive");
        model_given = true;
        break;
      case kIdealRobot:
        ideal_robot = true;
        break;
      case kIpocStart:
        o.ipoc_start = Count(a, name);
        break;
      case kNoRt:
        o.realtime = false;
        break;
      case kRtPrio:
        o.rt_priority = static_cast<int>(Count(a, name));
        if (o.rt_priority < 1 || o.rt_priority > 99) Usage("--rt-priority: 1..99");
        break;
      case kCpu:
        o.cpu = static_cast<int>(Count(a, name));
        if (o.cpu > 1023) Usage("--cpu: 0..1023");
        break;
      case kTimeout:
        o.timeout = static_cast<int>(Count(a, name));
        if (o.timeout < 1) Usage("--timeout: at least 1");
        timeout_given = true;
        break;
      case kContext:
        context_path = a;
        break;
      case kPrecision:
        o.precision = static_cast<int>(Count(a, name));
        if (o.precision < 1 || o.precision > 32) Usage("--precision: 1..32");
        precision_given = true;
        break;
      case kStopInput: {
        const size_t at = a.rfind('@');
        if (at == std::string::npos) Usage("--stop-input: expected VALUE@CYCLE, got '" + a + "'");
        o.stop_input.push_back({Count(a.substr(at + 1), name), Num(a.substr(0, at), name)});
        break;
      }
      case kTimeoutMode:
        if (a == "cumulative")
          o.timeout_consecutive = false;
        else if (a == "consecutive")
          o.timeout_consecutive = true;
        else
          Usage("--timeout-mode: cumulative or consecutive");
        break;
      case kProtoErr:
        if (a == "stop")
          o.protocol_errors_are_late = false;
        else if (a == "late")
          o.protocol_errors_are_late = true;
        else
          Usage("--protocol-errors: stop or late");
        break;
      case kPcLower: {
        auto v = List(a, 3, name);
        std::copy(v.begin(), v.end(), o.poscorr_lower_mm.begin());
        break;
      }
      case kPcUpper: {
        auto v = List(a, 3, name);
        std::copy(v.begin(), v.end(), o.poscorr_upper_mm.begin());
        break;
      }
      case kPcRot:
        o.poscorr_max_rot_deg = Num(a, name);
        break;
      case kPcmTrans:
        o.poscorrmon_trans_mm = Num(a, name);
        break;
      case kPcmRot:
        o.poscorrmon_rot_deg = Num(a, name);
        break;
      case kEngageInput:
        engage_input = a;
        break;
      case kEngageAt:
        engage_script.push_back({Count(a, name), 1.0});
        break;
      case kDisengageAt:
        engage_script.push_back({Count(a, name), 0.0});
        break;
      case kInput:
        input_specs.push_back(a);
        break;
      case kDrop:
        o.drop = Set(a, name);
        break;
      case kDup:
        o.duplicate = Set(a, name);
        break;
      case kReorder:
        o.reorder = Set(a, name);
        break;
      case kCorrupt:
        o.corrupt = Set(a, name);
        break;
      case kBurst:
        o.burst = Set(a, name);
        break;
      case kLoseAnswer:
        o.lose_answer = Set(a, name);
        break;
      case kBurstSize:
        o.burst_size = static_cast<int>(Count(a, name));
        if (o.burst_size < 1 || o.burst_size > 64) Usage("--burst-size: 1..64");
        break;
      case kJump:
        o.ipoc_jump = Set(a, name);
        break;
      case kJumpMs:
        o.ipoc_jump_ms = Count(a, name);
        break;
      case kSeed:
        o.random_seed = Count(a, name);
        break;
      case kStall:
        o.stall = Set(a, name);
        break;
      case kStallMs:
        o.stall_ms = static_cast<int>(Count(a, name));
        if (o.stall_ms < 1 || o.stall_ms > 60000) Usage("--stall-ms: 1..60000");
        break;
      case kCsv:
        o.csv_path = a;
        break;
      case kSummary:
        summary_path = a;
        break;
      case kQuiet:
        quiet = true;
        break;
      case kHelp:
        std::fputs(kUsage, stdout);
        return 0;
      default:
        Usage("unknown option");
    }
  }
  if (optind < argc) Usage(std::string("unexpected argument '") + argv[optind] + "'");
  if (cycles_given && seconds > 0) Usage("give --cycles or --seconds, not both");
  if (ideal_robot && model_given)
    Usage("give --ideal-robot or --dead-time-cycles / --drive-bandwidth-hz / --drive-damping");
  if (ideal_robot) o.robot = {0, 0, 1.0};
  if (seconds > 0) o.cycles = static_cast<uint64_t>(std::llround(seconds * 1000.0 / o.cycle_ms));

  try {
    o.config = sg::LoadRsiConfig(config_path);
  } catch (const sg::RsiConfigError& e) {
    std::fprintf(stderr, "krc4-sim: %s\n", e.what());
    return 1;
  }
  if (!context_path.empty()) {
    int precision = o.precision, timeout = o.timeout;
    try {
      sg::ReadRsiContextEthernet(context_path, &precision, &timeout);
    } catch (const std::runtime_error& e) {
      std::fprintf(stderr, "krc4-sim: %s\n", e.what());
      return 1;
    }
    if (!precision_given) o.precision = std::min(precision, 32);
    if (!timeout_given) o.timeout = timeout;
  }
  o.sensor_host = o.config.ip_number;
  o.sensor_port = o.config.port;
  if (!sensor.empty()) HostPort(sensor, "--sensor", &o.sensor_host, &o.sensor_port);
  if (!bind.empty()) HostPort(bind, "--bind", &o.bind_host, &o.bind_port);

  if (!engage_script.empty()) {
    const sg::RsiLayout& sl = o.config.send;
    if (engage_input.empty()) {
      if (sl.Find("Engage") >= 0) engage_input = "Engage";
      for (size_t i = 0; engage_input.empty() && i < sl.size(); ++i)
        if (!sl.fields[i].internal && sl.fields[i].type == sg::RsiType::kBool)
          engage_input = sl.fields[i].key;
      if (engage_input.empty())
        Usage("--engage-at-cycle: " + config_path + " has no BOOL input in SEND; use --input");
    }
    for (const auto& [cycle, value] : engage_script)
      o.inputs.push_back({cycle, engage_input, value});
  }
  for (const auto& spec : input_specs) {
    size_t eq = spec.find('='), at = spec.rfind('@');
    if (eq == std::string::npos || at == std::string::npos || at < eq)
      Usage("--input: expected TAG=VALUE@CYCLE, got '" + spec + "'");
    o.inputs.push_back({Count(spec.substr(at + 1), "--input"), spec.substr(0, eq),
                        Num(spec.substr(eq + 1, at - eq - 1), "--input")});
  }

  sg::Krc4Sim sim(o);
  g_sim = &sim;
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sg::Krc4SimResult r = sim.Run();
  g_sim = nullptr;

  if (!quiet || r.stop == sg::Krc4SimStop::kError)
    std::fputs(sg::FormatKrc4SimSummary(o, r, false).c_str(), stdout);
  if (!summary_path.empty()) {
    std::ofstream out(summary_path);
    out << sg::FormatKrc4SimSummary(o, r, true);
    if (!out) {
      std::fprintf(stderr, "krc4-sim: cannot write %s\n", summary_path.c_str());
      return 1;
    }
  }
  switch (r.stop) {
    case sg::Krc4SimStop::kDone:
    case sg::Krc4SimStop::kInterrupted:
    case sg::Krc4SimStop::kStopObject:
      return 0;
    case sg::Krc4SimStop::kRsiTimeout:
      return 2;
    case sg::Krc4SimStop::kProtocolError:
      return 3;
    case sg::Krc4SimStop::kPoscorrMon:
      return 4;
    case sg::Krc4SimStop::kError:
      break;
  }
  std::fprintf(stderr, "krc4-sim: %s\n", r.message.c_str());
  return 1;
}
