fn main() {
    println!("splash-tools: replay and report arrive with the tools issue");
}
