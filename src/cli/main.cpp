#include <exception>
#include <iostream>

#include "chainshift/error.h"
#include "commands.h"

int main(int argc, char** argv) {
  CLI::App app{"chainshift: kinematic-chain motion retargeting"};
  app.require_subcommand(1);
  chainshift::cli::register_inspect(app);
  chainshift::cli::register_match(app);
  chainshift::cli::register_retarget(app);
  chainshift::cli::register_bake(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const chainshift::Error& e) {
    std::cerr << "chainshift: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "chainshift: internal error: " << e.what() << "\n";
    return 3;
  }
  return 0;
}
