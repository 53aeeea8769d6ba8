"""Walking on the cart-table model: the closed-loop runner, its metrics and plots."""
