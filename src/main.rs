fn main() {
    std::process::exit(polytap::cli::main());
}
