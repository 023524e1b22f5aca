//! Methods are parsed once, at the configuration's edge: every name round
//! trips through a configuration file, an unknown one is refused naming the
//! field, its line and the choices.

use tacl_train::{Method, TrainConfig};

#[test]
fn methods_parse_once_and_unknown_ones_are_named() {
    for m in Method::ALL {
        assert_eq!(Method::parse(m.name()).unwrap(), m);
        let cfg = TrainConfig {
            tasks: tacl_train::config::TasksConfig {
                source: m,
                ..Default::default()
            },
            ..Default::default()
        };
        let text = toml::to_string(&cfg).unwrap();
        assert!(
            text.contains(&format!("source = \"{}\"", m.name())),
            "{text}"
        );
        let back: TrainConfig = toml::from_str(&text).unwrap();
        assert_eq!(back.tasks.source, m);
    }
    assert!(Method::Tacl.is_tacl() && Method::TaclNoCvae.is_tacl() && !Method::Hcl.is_tacl());
    assert!(Method::Tacl.cvae() && !Method::TaclNoCvae.cvae());
    let e = Method::parse("magic").unwrap_err().to_string();
    assert!(
        e.contains("tasks.source") && e.contains("tacl-nocvae"),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run.toml");
    std::fs::write(&p, "seed = 2\n\n[tasks]\nsource = \"magic\"\n").unwrap();
    let e = TrainConfig::load(&p).unwrap_err().to_string();
    assert!(
        e.contains("run.toml")
            && e.contains("tasks.source (line 4, column 10)")
            && e.contains("randst"),
        "{e}"
    );
}
