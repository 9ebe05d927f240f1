// Generated once by burn-onnx 0.22.0 (ModelGen, LoadStrategy::Bytes) from
// models/reference/tiny/model.onnx and committed (see tests/burn_onnx/README.md); do not edit.
#![allow(missing_docs, clippy::all)]
extern crate alloc;
use burn::nn::Linear;
use burn::nn::LinearConfig;
use burn::prelude::*;
use burn::tensor::Bytes;
use burn_store::BurnpackStore;
use burn_store::ModuleSnapshot;

#[derive(Module, Debug)]
pub struct Model {
    constant1: burn::module::Param<Tensor<1>>,
    constant2: burn::module::Param<Tensor<1>>,
    constant3: burn::module::Param<Tensor<1>>,
    constant4: burn::module::Param<Tensor<1>>,
    constant5: burn::module::Param<Tensor<1>>,
    constant6: burn::module::Param<Tensor<1>>,
    constant7: burn::module::Param<Tensor<1>>,
    constant9: burn::module::Param<Tensor<2>>,
    constant18: burn::module::Param<Tensor<1>>,
    constant19: burn::module::Param<Tensor<1>>,
    constant20: burn::module::Param<Tensor<1>>,
    constant21: burn::module::Param<Tensor<1>>,
    constant22: burn::module::Param<Tensor<1>>,
    constant23: burn::module::Param<Tensor<1>>,
    constant24: burn::module::Param<Tensor<1>>,
    constant25: burn::module::Param<Tensor<1>>,
    constant26: burn::module::Param<Tensor<1>>,
    constant27: burn::module::Param<Tensor<1>>,
    linear1: Linear,
    linear2: Linear,
    linear3: Linear,
    #[module(skip)]
    device: Device,
}

impl Model {
    /// Load model weights from in-memory bytes.
    ///
    /// The bytes must be the contents of a `.bpk` file.
    pub fn from_bytes(bytes: Bytes, device: &Device) -> Self {
        let mut model = Self::new(device);
        let mut store = BurnpackStore::from_bytes(Some(bytes));
        model
            .load_from(&mut store)
            .unwrap_or_else(|e| panic!("Failed to load burnpack bytes: {e}"));
        model
    }
}

impl Model {
    #[allow(unused_variables)]
    pub fn new(device: &Device) -> Self {
        let constant1: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant2: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant3: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant4: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant5: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant6: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant7: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<1>::zeros([3], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [3].into(),
        );
        let constant9: burn::module::Param<Tensor<2>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| Tensor::<2>::zeros([1, 2], (device, burn::tensor::DType::F32)),
            device.clone(),
            false,
            [1, 2].into(),
        );
        let constant18: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([3000f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant19: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([13000f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant20: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([3.1415927410125732f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant21: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([2666.39990234375f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant22: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([3999.699951171875f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant23: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([13332.2001953125f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant24: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([1.2120236158370972f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant25: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([19998.5f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant26: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([0.4000000059604645f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let constant27: burn::module::Param<Tensor<1>> = burn::module::Param::uninitialized(
            burn::module::ParamId::new(),
            move |device, _require_grad| {
                Tensor::<1>::from_data(
                    burn::tensor::TensorData::from([1f64]),
                    (device, burn::tensor::DType::F32),
                )
            },
            device.clone(),
            false,
            [1].into(),
        );
        let linear1 = LinearConfig::new(6, 6).with_bias(true).init(device);
        let linear2 = LinearConfig::new(6, 6).with_bias(true).init(device);
        let linear3 = LinearConfig::new(6, 2).with_bias(true).init(device);
        Self {
            constant1,
            constant2,
            constant3,
            constant4,
            constant5,
            constant6,
            constant7,
            constant9,
            constant18,
            constant19,
            constant20,
            constant21,
            constant22,
            constant23,
            constant24,
            constant25,
            constant26,
            constant27,
            linear1,
            linear2,
            linear3,
            device: device.clone(),
        }
    }

    #[allow(clippy::let_and_return, clippy::approx_constant)]
    pub fn forward(
        &self,
        vessel: Tensor<1, Int>,
        x: Tensor<1>,
        t: Tensor<1>,
    ) -> (Tensor<1>, Tensor<1>, Tensor<1>, Tensor<1>) {
        let constant1_out1 = self.constant1.val();
        let constant2_out1 = self.constant2.val();
        let constant3_out1 = self.constant3.val();
        let constant4_out1 = self.constant4.val();
        let constant5_out1 = self.constant5.val();
        let constant6_out1 = self.constant6.val();
        let constant7_out1 = self.constant7.val();
        let constant9_out1 = self.constant9.val();
        let constant18_out1 = self.constant18.val();
        let constant19_out1 = self.constant19.val();
        let constant20_out1 = self.constant20.val();
        let constant21_out1 = self.constant21.val();
        let constant22_out1 = self.constant22.val();
        let constant23_out1 = self.constant23.val();
        let constant24_out1 = self.constant24.val();
        let constant25_out1 = self.constant25.val();
        let constant26_out1 = self.constant26.val();
        let constant27_out1 = self.constant27.val();
        let gather1_out1 = {
            let axis_size = constant1_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant1_out1.take::<1, 1>(0, indices)
        };
        let gather2_out1 = {
            let axis_size = constant2_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant2_out1.take::<1, 1>(0, indices)
        };
        let gather3_out1 = {
            let axis_size = constant3_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant3_out1.take::<1, 1>(0, indices)
        };
        let gather4_out1 = {
            let axis_size = constant4_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant4_out1.take::<1, 1>(0, indices)
        };
        let gather5_out1 = {
            let axis_size = constant5_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant5_out1.take::<1, 1>(0, indices)
        };
        let gather6_out1 = {
            let axis_size = constant6_out1.dims()[0] as i64;
            let negative = vessel.clone().clone().lower_elem(0i64);
            let corrected = vessel.clone().clone() + axis_size;
            let indices = vessel.clone().mask_where(negative, corrected);
            constant6_out1.take::<1, 1>(0, indices)
        };
        let gather7_out1 = {
            let axis_size = constant7_out1.dims()[0] as i64;
            let negative = vessel.clone().lower_elem(0i64);
            let corrected = vessel.clone() + axis_size;
            let indices = vessel.mask_where(negative, corrected);
            constant7_out1.take::<1, 1>(0, indices)
        };
        let div1_out1 = x.div(gather1_out1);
        let reshape1_out1 = t.reshape([-1, 1]);
        let mul1_out1 = reshape1_out1.mul(constant9_out1);
        let cos1_out1 = mul1_out1.clone().cos();
        let sin1_out1 = mul1_out1.sin();
        let reshape2_out1 = div1_out1.clone().reshape([-1, 1]);
        let reshape3_out1 = gather7_out1.reshape([-1, 1]);
        let concat1_out1 = burn::tensor::Tensor::cat([cos1_out1, sin1_out1, reshape2_out1, reshape3_out1].into(), 1);
        let linear1_out1 = self.linear1.forward(concat1_out1);
        let tanh1_out1 = linear1_out1.tanh();
        let linear2_out1 = self.linear2.forward(tanh1_out1);
        let tanh2_out1 = linear2_out1.tanh();
        let linear3_out1 = self.linear3.forward(tanh2_out1);
        let gather8_out1 = {
            let sliced = linear3_out1.clone().slice(s![.., 0]);
            sliced.squeeze_dim::<1usize>(1)
        };
        let gather9_out1 = {
            let sliced = linear3_out1.slice(s![.., 1]);
            sliced.squeeze_dim::<1usize>(1)
        };
        let mul2_out1 = gather6_out1.mul(gather8_out1);
        let add1_out1 = gather5_out1.add(mul2_out1);
        let mul3_out1 = constant18_out1.mul(gather9_out1);
        let add2_out1 = constant19_out1.add(mul3_out1);
        let mul4_out1 = gather3_out1.mul(div1_out1);
        let add3_out1 = gather2_out1.add(mul4_out1);
        let mul5_out1 = add3_out1.clone().mul(add3_out1);
        let mul6_out1 = constant20_out1.mul(mul5_out1);
        let sub1_out1 = add2_out1.clone().sub(constant21_out1);
        let div2_out1 = sub1_out1.div(constant22_out1);
        let atan1_out1 = div2_out1.atan();
        let sub2_out1 = atan1_out1.sub(constant24_out1);
        let mul7_out1 = constant25_out1.mul(sub2_out1);
        let sub3_out1 = add2_out1.clone().sub(constant23_out1);
        let mul8_out1 = constant26_out1.mul(sub3_out1);
        let add4_out1 = mul8_out1.add(mul7_out1);
        let mul9_out1 = add4_out1.mul(gather4_out1);
        let add5_out1 = constant27_out1.add(mul9_out1);
        let mul10_out1 = mul6_out1.mul(add5_out1);
        let mul11_out1 = add1_out1.clone().mul(mul10_out1.clone());
        (add1_out1, add2_out1, mul10_out1, mul11_out1)
    }
}
