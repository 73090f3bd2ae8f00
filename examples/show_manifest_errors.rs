fn main() {
    for p in std::env::args().skip(1) {
        match poretrap::manifest::from_path(std::path::Path::new(&p)) {
            Ok(_) => println!("{p}: OK"),
            Err(e) => println!("{e}"),
        }
    }
}
