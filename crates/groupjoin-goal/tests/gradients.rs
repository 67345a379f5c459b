//! Every trainable variable of the goal decoder receives a non-zero gradient (candle's
//! fused layer norm and `softmax_last_dim` would silently cut the graph; none is used).

use candle_core::{DType, Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use groupjoin_geometry::{Obstacle, Person, math::Point2};
use groupjoin_goal::features::Features;
use groupjoin_goal::model::{Config, Model, loss};
use groupjoin_goal::{GoalInput, batch};

#[test]
fn every_variable_gets_a_gradient() {
    let cfg = Config { size: 16, ..Config::default() };
    let varmap = VarMap::new();
    let model = Model::new(&cfg, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
    let members: Vec<Person> = (0..3).map(|i| Person::new(i, Point2::new(i as f64 * 0.8, 0.0), Some(3.0))).collect();
    let others = [Person::new(9, Point2::new(1.0, 2.0), None)];
    let obstacles = [Obstacle::circle(Point2::new(-1.0, 1.0), 0.3).unwrap()];
    let text: Vec<f32> = (0..384).map(|i| (i as f32 * 0.37).sin() * 0.05).collect();
    let input = GoalInput::new(&members, &others, &obstacles, 0.3, &text);
    let f = Features::for_model(&input, &cfg);
    let x = batch(&[&f, &f], &[&text, &text], &Device::Cpu).unwrap();
    let n = cfg.size * cfg.size;
    let target = Tensor::from_vec(
        (0..2 * 3 * n).map(|i| ((i % 7) as f32 - 3.0) / 3.0).collect::<Vec<_>>(),
        (2, 3, 16, 16),
        &Device::Cpu,
    )
    .unwrap();
    let weight = Tensor::ones((2, 2, 16, 16), DType::F32, &Device::Cpu).unwrap();
    let l = loss(&model.forward(&x).unwrap(), &target, &weight).unwrap();
    let grads = l.backward().unwrap();
    let vars = varmap.data().lock().unwrap();
    assert!(vars.len() > 30, "{} variables", vars.len());
    for (name, var) in vars.iter() {
        let g = grads.get(var.as_tensor()).unwrap_or_else(|| panic!("{name}: no gradient"));
        let norm = g.sqr().unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(norm > 0.0, "{name}: zero gradient");
    }
}
