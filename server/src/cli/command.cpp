#include "command.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "rovlab/core/ident/identify.hpp"
#include "rovlab/core/types.hpp"
#include "rovlab/io/documents.hpp"

namespace rovlab::cli {

const std::string& next_value(const std::vector<std::string>& args, std::size_t& i) {
  if (i + 1 >= args.size()) throw BadArgument(args[i] + " needs a value");
  return args[++i];
}

double parse_number(const std::string& flag, const std::string& v) {
  try {
    std::size_t pos = 0;
    const double d = std::stod(v, &pos);
    if (pos != v.size() || !std::isfinite(d)) throw std::invalid_argument(v);
    return d;
  } catch (const std::exception&) {
    throw BadArgument(flag + ": '" + v + "' is not a number");
  }
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw BadArgument("cannot read '" + path + "'");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

int command_error(const char* name, std::ostream& err) {
  const std::string who = std::string("rovlab ") + name + ": ";
  try {
    throw;
  } catch (const BadArgument& e) {
    err << who << e.what() << "\n";
  } catch (const ident::IdentError& e) {
    err << who << e.what() << "\n";
  } catch (const io::DocumentError& e) {
    err << who << e.what() << "\n";
  } catch (const ModelError& e) {
    err << who << e.what() << "\n";
  } catch (const SimulationError& e) {
    err << who << "the model could not be simulated: " << e.what() << "\n";
    return 1;
  }
  return 2;
}

}  // namespace rovlab::cli
