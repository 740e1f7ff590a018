// The controller: construction, public accessors, execute() of one block.

#include "controller_impl.hpp"

#include <string_view>

namespace pivot::interp {

// ------------------------------------------------------------------------

Controller::Controller(const kin::MachineModel& machine, offsets::Store& store, Options options,
                       ParameterAccess* parameters)
    : impl_(std::make_unique<Impl>(machine, store, std::move(options))) {
  if (!parameters) {
    impl_->five.default_params = std::make_unique<DefaultParameters>(machine);
    parameters = impl_->five.default_params.get();
  }
  impl_->five.params = parameters;
  impl_->five.g54_model = machine;
  impl_->five.g54_pose = kin::PoseCache(machine);
  if (store.axis_count() != machine.axis_count())
    throw std::invalid_argument("offsets store has " + std::to_string(store.axis_count()) + " axes, machine has " +
                                std::to_string(machine.axis_count()));
  kin::Joints& q = impl_->q_machine;
  q = kin::Joints::Zero(machine.axis_count());
  for (int i = 0; i < machine.axis_count(); ++i) {
    const kin::Axis& a = machine.axes[static_cast<size_t>(i)];
    q(i) = a.home;
    Impl::AxisTable& t = impl_->axis_table;
    const auto k = static_cast<size_t>(i);
    t.lo[k] = a.continuous ? -std::numeric_limits<double>::infinity() : a.min - 1e-9;
    t.hi[k] = a.continuous ? std::numeric_limits<double>::infinity() : a.max + 1e-9;
    t.rotary[k] = a.type == kin::AxisType::Rotary;
  }
  impl_->dev.skip_work = q;
  impl_->ax = machine.find_axis("X");
  impl_->ay = machine.find_axis("Y");
  impl_->az = machine.find_axis("Z");
  for (int k = 0; k < 26; ++k) {
    char l = static_cast<char>('A' + k);
    impl_->axis_of_letter[static_cast<size_t>(k)] = static_cast<int8_t>(machine.find_axis(std::string_view(&l, 1)));
    const int8_t axis = impl_->axis_of_letter[static_cast<size_t>(k)];
    impl_->plain_letter[static_cast<size_t>(k)] = l == 'G'                         ? Impl::kPlainG
                                                  : l == 'F'                       ? Impl::kPlainF
                                                  : is_axis_letter(l) && axis >= 0 ? axis
                                                                                   : Impl::kPlainOther;
  }
  impl_->vars.locals.assign(static_cast<size_t>(impl_->options.max_macro_levels) + 1, {});
  for (auto& lv : impl_->vars.locals)
    for (Value& v : lv) v = Value{0, true};
}

Controller::~Controller() = default;

const ModalState& Controller::modal() const { return impl_->modal; }
const kin::Joints& Controller::machine_position() const { return impl_->q_machine; }
const RunSummary& Controller::summary() const { return impl_->summary; }
const kin::MachineModel& Controller::machine() const { return impl_->machine; }

void Controller::attach_skip_sensor(SkipSensor* s) { impl_->dev.skip_sensor = s; }
void Controller::attach_print_device(PrintDevice* d) { impl_->dev.printer = d; }
void Controller::attach_program_library(ProgramLibrary* l) { impl_->flow.library = l; }

offsets::Store make_store(const kin::MachineModel& machine) {
  std::vector<std::string> names;
  std::vector<bool> rotary;
  for (const kin::Axis& a : machine.axes) {
    names.push_back(a.name);
    rotary.push_back(a.type == kin::AxisType::Rotary);
  }
  return offsets::Store(names, rotary);
}

kin::Joints Controller::work_position() const {
  return impl_->program_position(impl_->modal, impl_->q_machine, impl_->frame);
}

kin::Joints Controller::work_origin() const { return impl_->origins(impl_->modal, impl_->frame); }

double Controller::tool_length_mm() const { return impl_->length_for(impl_->modal); }

bool Controller::execute(const Block& b, const std::string& file, MotionSink& sink,
                         std::vector<Diagnostic>& diagnostics) {
  Impl& I = *impl_;
  I.diags = &diagnostics;
  I.run_sink = &sink;
  I.current_file = I.intern(file);
  I.current_line = b.line;
  if (b.kind != StatementKind::Nc)
    return I.alarm(b.statement_column, alarm::kImproperMacroCommand, "macro statements need run_file");
  // the block's own motions carry its TAG; a refused block leaves the tag as it was
  const std::string* tag = I.current_tag;
  const int tag_line = I.current_tag_line;
  if (!b.tag.empty()) {
    I.current_tag = I.intern(b.tag);
    I.current_tag_line = b.line;
  }
  BlockPlan plan;
  if (!I.prepare(b, plan)) {
    I.current_tag = tag;
    I.current_tag_line = tag_line;
    return false;
  }
  I.commit(plan, sink);
  return true;
}

std::string Controller::machine_hint(const std::string& program_path) {
  // Only the documented form names a machine: a line that is, blanks aside,
  // exactly `(MACHINE name)` with MACHINE in capitals and one name (a
  // machine name or a path, no blanks or parentheses). Comments that merely
  // begin with the word ("(MACHINE COORDINATES)", "(machine zero ...)") are
  // comments.
  constexpr std::string_view kOpen = "(MACHINE ";
  std::ifstream in(program_path);
  std::string line;
  for (int k = 0; k < 50 && std::getline(in, line); ++k) {
    const size_t first = line.find_first_not_of(" \t\r");
    const size_t last = line.find_last_not_of(" \t\r");
    if (first == std::string::npos) continue;
    const std::string_view text = std::string_view(line).substr(first, last - first + 1);
    if (text.size() <= kOpen.size() + 1 || text.substr(0, kOpen.size()) != kOpen || text.back() != ')') continue;
    const std::string_view name = text.substr(kOpen.size(), text.size() - kOpen.size() - 1);
    if (name.find_first_of(" \t()") == std::string_view::npos) return std::string(name);
  }
  return {};
}

}  // namespace pivot::interp
